#include "recorder/bag_play.hpp"

#include <fmt/format.h>

#include <algorithm>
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
#include "recorder/recorder_setup.hpp"
#include "recorder/topic_codec.hpp"
#include "testbed/node_common.hpp"
#include "transport/clock.hpp"
#include "transport/topics.hpp"

namespace dofc::recorder {
int RunBagPlay(const PlayOptions& o) {
  if (!(o.rate > 0.0)) {
    throw model::InputError(fmt::format("dofc bag play --rate {}: must be > 0", o.rate));
  }
  if (o.end_s >= 0.0 && o.end_s < o.start_s) {
    throw model::InputError(
        fmt::format("dofc bag play: --end {} is before --start {}", o.end_s, o.start_s));
  }
  if (o.lockstep) {
    for (const auto& t : o.topics) {
      if (t == transport::kCommandTopic) {
        throw model::InputError("dofc bag play --lockstep: dofc/command is what the replay waits "
                                "for; do not play it");
      }
    }
  }
  nodes::InstallStopHandlers();
  const record::FileSource src(o.file);
  const record::McapReader reader(src);
  const record::RecordingInfo& info = reader.info();

  nodes::JoinOptions join;
  join.domain_id =
      o.domain_id >= 0 ? static_cast<uint32_t>(o.domain_id) : DomainFromEnvironment().value_or(0);
  join.partition = !o.partition.empty() ? o.partition : PartitionFromEnvironment();
  join.all_interfaces = o.all_interfaces;
  transport::Participant participant(join.transport());

  // One republisher per played channel.
  std::map<uint16_t, std::unique_ptr<Republisher>> out;
  for (const auto& [id, c] : info.channels) {
    bool wanted = o.topics.empty();
    for (const auto& t : o.topics) wanted = wanted || t == c.topic;
    if (o.lockstep && c.topic == transport::kCommandTopic) wanted = false;  // the consumers' output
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

  // Lockstep gate: the commands of the consumers (sa nodes) seen so far, by station.
  std::unique_ptr<transport::Reader<dofc_wire_Command>> commands;
  std::map<uint32_t, int64_t> command_step;
  std::vector<dofc_wire_Command> got;
  int64_t gated_step = -1;
  uint64_t gate_timeouts = 0;
  if (o.lockstep) commands = std::make_unique<transport::Reader<dofc_wire_Command>>(participant);
  auto wait_commands = [&](int64_t step) {
    const auto gate_until = std::chrono::steady_clock::now() +
                            std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                std::chrono::duration<double>(o.gate_timeout_s));
    while (!nodes::StopRequested()) {
      commands->Take(got, 256);
      for (const auto& c : got) {
        auto& s = command_step[c.station];
        s = std::max(s, c.step);
      }
      uint32_t answered = 0;
      for (const auto& [station, s] : command_step) answered += s >= step ? 1 : 0;
      if (answered >= commands->Matched() && commands->Matched() > 0) return;
      if (std::chrono::steady_clock::now() > gate_until) {
        ++gate_timeouts;
        return;
      }
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
  };
  const uint64_t first = info.statistics.message_start_time_ns;
  const auto start_ns = first + static_cast<uint64_t>(o.start_s * 1e9);
  const uint64_t end_ns =
      o.end_s < 0.0 ? UINT64_MAX : first + static_cast<uint64_t>(o.end_s * 1e9);
  const int64_t t0 = transport::NowMonotonicNs();
  uint64_t played = 0, failed = 0;
  // Step of a sensor or measurement payload (the loop step k), else -1.
  auto step_of = [&](const record::Channel& c, const record::MessageView& m) -> int64_t {
    const TopicCodec* codec = FindTopic(c.topic);
    if (c.topic != transport::kSensorTopic && c.topic != transport::kMeasurementTopic) return -1;
    const auto msg = codec->ToMessage(c.message_encoding, m.data, m.size);
    return msg->GetReflection()->GetInt64(*msg, msg->GetDescriptor()->FindFieldByName("step"));
  };
  if (!o.lockstep) {
    reader.ReadMessages([&](const record::MessageView& m, const record::Channel& c) {
      if (nodes::StopRequested()) return;
      const auto it = out.find(m.channel_id);
      if (it == out.end() || m.log_time_ns < start_ns || m.log_time_ns > end_ns) return;
      const double offset_ns = static_cast<double>(m.log_time_ns - start_ns) / o.rate;
      nodes::SleepUntilMonotonicNs(t0 + static_cast<int64_t>(offset_ns));
      if (it->second->Write(c.message_encoding, m.data, m.size) < 0) ++failed;
      ++played;
    });
  } else {
    // The file is in the recorder's receive order, which need not be causal across topics (a
    // peer's measurement of step k may be taken after the plant's sensor sample of step k+1).
    // Lockstep replays by step: sensor samples of k, then measurements of k, then whatever came
    // in between (gain rows, statuses), then the gate, then step k+1.
    struct Pending {
      int64_t step;
      int rank;
      uint16_t channel;
      std::string encoding;
      std::string payload;
    };
    std::vector<Pending> queue;
    int64_t last_step = -1;
    reader.ReadMessages([&](const record::MessageView& m, const record::Channel& c) {
      if (!out.count(m.channel_id) || m.log_time_ns < start_ns || m.log_time_ns > end_ns) return;
      const int64_t k = step_of(c, m);
      const int rank = c.topic == transport::kSensorTopic ? 0 : k >= 0 ? 1 : 2;
      if (rank == 0) last_step = std::max(last_step, k);
      queue.push_back({rank == 2 ? last_step : k, rank, m.channel_id, c.message_encoding,
                       std::string(reinterpret_cast<const char*>(m.data), m.size)});
    });
    std::stable_sort(queue.begin(), queue.end(), [](const Pending& a, const Pending& b) {
      return a.step != b.step ? a.step < b.step : a.rank < b.rank;
    });
    for (const Pending& p : queue) {
      if (nodes::StopRequested()) break;
      if (p.rank == 0 && p.step > gated_step) {
        if (p.step > 0) wait_commands(p.step - 1);
        gated_step = p.step;
      }
      if (out.at(p.channel)->Write(p.encoding, reinterpret_cast<const uint8_t*>(p.payload.data()),
                                   p.payload.size()) < 0) {
        ++failed;
      }
      ++played;
    }
  }
  for (auto& [id, w] : out) w->WaitForAcks(std::chrono::seconds(2));
  if (o.lockstep && gate_timeouts > 0) {
    std::cerr << fmt::format("dofc bag play: warning: {} lockstep gates timed out after {} s "
                             "(a consumer did not answer)\n",
                             gate_timeouts, o.gate_timeout_s);
  }
  std::cerr << fmt::format(
      "dofc bag play: {} messages republished in {:.3f} s ({} write "
      "errors), domain {} partition '{}'\n",
      played, static_cast<double>(transport::NowMonotonicNs() - t0) / 1e9, failed, join.domain_id,
      join.partition);
  return failed == 0 && gate_timeouts == 0 ? 0 : 1;
}

}  // namespace dofc::recorder
