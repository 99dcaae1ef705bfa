#include "recorder/bag_play.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <ctime>
#include <iostream>
#include <map>
#include <memory>
#include <thread>

#include "model/input_error.hpp"
#include "record/byte_io.hpp"
#include "record/mcap_reader.hpp"
#include "recorder/topic_codec.hpp"
#include "testbed/node_common.hpp"

namespace dofc::recorder {
namespace {

int64_t MonotonicNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

void SleepUntil(int64_t t_ns) {
  timespec ts{};
  ts.tv_sec = t_ns / 1000000000;
  ts.tv_nsec = t_ns % 1000000000;
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    if (nodes::StopRequested()) return;
  }
}

}  // namespace

int RunBagPlay(const PlayOptions& o) {
  if (!(o.rate > 0.0)) {
    throw model::InputError(fmt::format("dofc bag play --rate {}: must be > 0", o.rate));
  }
  if (o.end_s >= 0.0 && o.end_s < o.start_s) {
    throw model::InputError(
        fmt::format("dofc bag play: --end {} is before --start {}", o.end_s, o.start_s));
  }
  nodes::InstallStopHandlers();
  const record::FileSource src(o.file);
  const record::McapReader reader(src);
  const record::RecordingInfo& info = reader.info();

  nodes::JoinOptions join;
  const char* env_domain = std::getenv("DOFC_DOMAIN");
  const char* env_partition = std::getenv("DOFC_PARTITION");
  join.domain_id = o.domain_id >= 0 ? static_cast<uint32_t>(o.domain_id)
                   : env_domain != nullptr
                       ? static_cast<uint32_t>(std::strtoul(env_domain, nullptr, 10))
                       : 0;
  join.partition = !o.partition.empty() ? o.partition
                   : env_partition != nullptr ? env_partition
                                              : "";
  join.all_interfaces = o.all_interfaces;
  transport::Participant participant(join.transport());

  // One republisher per played channel.
  std::map<uint16_t, std::unique_ptr<Republisher>> out;
  for (const auto& [id, c] : info.channels) {
    bool wanted = o.topics.empty();
    for (const auto& t : o.topics) wanted = wanted || t == c.topic;
    if (!wanted) continue;
    const TopicCodec* codec = FindTopic(c.topic);
    if (codec == nullptr) {
      std::cerr << fmt::format("dofc bag play: skipping channel {} ({}): not a dofc topic\n", id,
                               c.topic);
      continue;
    }
    out[id] = codec->MakeRepublisher(participant);
  }
  for (const auto& t : o.topics) {
    bool found = false;
    for (const auto& [id, c] : info.channels) found = found || (c.topic == t && out.count(id));
    if (!found) {
      throw model::InputError(fmt::format("dofc bag play {}: topic '{}' is not in the file",
                                          o.file, t));
    }
  }
  // Wait for readers on every played topic (bounded).
  const auto until = std::chrono::steady_clock::now() +
                     std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                         std::chrono::duration<double>(o.wait_readers_s));
  while (std::chrono::steady_clock::now() < until && !nodes::StopRequested()) {
    bool all = true;
    for (const auto& [id, w] : out) all = all && w->Matched() >= o.min_readers;
    if (all) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }

  const uint64_t first = info.statistics.message_start_time_ns;
  const auto start_ns = first + static_cast<uint64_t>(o.start_s * 1e9);
  const uint64_t end_ns =
      o.end_s < 0.0 ? UINT64_MAX : first + static_cast<uint64_t>(o.end_s * 1e9);
  const int64_t t0 = MonotonicNs();
  uint64_t played = 0, failed = 0;
  reader.ReadMessages([&](const record::MessageView& m, const record::Channel& c) {
    if (nodes::StopRequested()) return;
    const auto it = out.find(m.channel_id);
    if (it == out.end() || m.log_time_ns < start_ns || m.log_time_ns > end_ns) return;
    const double offset_ns = static_cast<double>(m.log_time_ns - start_ns) / o.rate;
    SleepUntil(t0 + static_cast<int64_t>(offset_ns));
    if (it->second->Write(c.message_encoding, m.data, m.size) < 0) ++failed;
    ++played;
  });
  for (auto& [id, w] : out) w->WaitForAcks(std::chrono::seconds(2));
  std::cerr << fmt::format("dofc bag play: {} messages republished in {:.3f} s ({} write "
                           "errors), domain {} partition '{}'\n",
                           played, static_cast<double>(MonotonicNs() - t0) / 1e9, failed,
                           join.domain_id, join.partition);
  return failed == 0 ? 0 : 1;
}

}  // namespace dofc::recorder
