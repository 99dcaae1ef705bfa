#include "recorder/recorder_node.hpp"

#include <fmt/format.h>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>

#include "model/input_error.hpp"
#include "record/record_error.hpp"
#include "recorder/completeness.hpp"
#include "recorder/raw_reader.hpp"
#include "recorder/recording_writer.hpp"
#include "testbed/node_common.hpp"
#include "transport/node_names.hpp"
#include "transport/topic_names.hpp"

namespace dofc::recorder {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using nlohmann::json;
using model::InputError;

std::atomic<bool> g_snapshot{false};
void OnSnapshotSignal(int) { g_snapshot.store(true); }

struct Run {
  uint32_t domain = 0;
  std::string partition;
  int pairs = -1;
};

Run Resolve(const RecorderOptions& o) {
  Run r;
  if (!o.join_dir.empty()) {
    const fs::path run_json = fs::path(o.join_dir) / "run.json";
    std::ifstream f(run_json);
    if (!f) {
      throw InputError(fmt::format("dofc record --join {}: no {} (is this the --out directory of "
                                   "a `dofc testbed run`?)",
                                   o.join_dir, run_json.string()));
    }
    json j;
    try {
      j = json::parse(f);
      r.domain = j.at("domain").get<uint32_t>();
      r.partition = j.value("partition", "");
      if (j.contains("stations")) r.pairs = static_cast<int>(j["stations"].size());
    } catch (const json::exception& e) {
      throw InputError(fmt::format("{}: not a testbed run.json ({}); it needs 'domain' and "
                                   "'partition'",
                                   run_json.string(), e.what()));
    }
  } else {
    const char* env_domain = std::getenv("DOFC_DOMAIN");
    const char* env_partition = std::getenv("DOFC_PARTITION");
    if (env_domain != nullptr) r.domain = static_cast<uint32_t>(std::strtoul(env_domain, nullptr, 10));
    if (env_partition != nullptr) r.partition = env_partition;
  }
  if (o.domain_id >= 0) r.domain = static_cast<uint32_t>(o.domain_id);
  if (!o.partition.empty()) r.partition = o.partition;
  if (o.expect_pairs >= 0) r.pairs = o.expect_pairs;
  return r;
}

// Writers the recorder waits for before READY, by topic, for n pairs.
uint32_t ExpectedWriters(const std::string& topic, int n) {
  const auto pairs = static_cast<uint32_t>(n);
  if (topic == transport::kMeasurementTopic || topic == transport::kCommandTopic) return pairs;
  if (topic == transport::kStatusTopic) return pairs + 2;  // plant, coordinator, the pairs
  return 1;                                      // sensor, gain, plant_state
}

}  // namespace

int RunRecorder(const RecorderOptions& o) {
  nodes::InstallStopHandlers();
  struct sigaction sa {};
  sa.sa_handler = OnSnapshotSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGUSR1, &sa, nullptr);

  const Run run = Resolve(o);
  std::vector<const TopicCodec*> topics;
  if (o.topics.empty()) {
    for (const auto& t : AllTopics()) topics.push_back(t.get());
  } else {
    for (const auto& name : o.topics) {
      const TopicCodec* t = FindTopic(name);
      if (t == nullptr) {
        std::string known;
        for (const auto& k : AllTopics()) known += std::string(" ") + k->topic();
        throw InputError(fmt::format("dofc record --topics: unknown topic '{}'; known:{}", name,
                                     known));
      }
      topics.push_back(t);
    }
  }
  RecordingFileOptions fo;
  fo.path = !o.out.empty()            ? o.out
            : !o.join_dir.empty()     ? (fs::path(o.join_dir) / "recording.mcap").string()
                                      : std::string("recording.mcap");
  fo.encoding = o.encoding;
  if (o.encoding != "protobuf" && o.encoding != "cdr") {
    throw InputError(fmt::format("dofc record --encoding {}: use protobuf or cdr", o.encoding));
  }
  try {
    fo.mcap.compression = record::ParseCompression(o.compression);
  } catch (const std::invalid_argument& e) {
    throw InputError(fmt::format("dofc record --compression: {}", e.what()));
  }
  fo.mcap.chunk_size_bytes = static_cast<uint64_t>(o.chunk_kb * 1024.0);
  if (!(o.chunk_ms > 0.0) || o.chunk_ms > 3.6e6) {
    throw InputError(fmt::format("dofc record --chunk-ms {}: must be > 0 and at most 3600000 "
                                 "(one hour)",
                                 o.chunk_ms));
  }
  fo.mcap.chunk_duration_ns = static_cast<uint64_t>(o.chunk_ms * 1e6);
  fo.split_size_bytes = static_cast<uint64_t>(o.split_size_mb * 1024.0 * 1024.0);
  fo.split_duration_s = o.split_duration_s;
  fo.snapshot_s = o.snapshot_s;
  fo.buffer_bytes = static_cast<size_t>(o.buffer_mb * 1024.0 * 1024.0);

  nodes::JoinOptions join;
  join.domain_id = run.domain;
  join.partition = run.partition;
  join.all_interfaces = o.all_interfaces;
  join.interface_address = o.interface_address;
  join.peers = o.peers;
  join.secure_dir = o.secure_dir;
  transport::TransportOptions to = join.transport(transport::kRecorderNode);
  // A larger socket receive buffer than Linux's default 208 KB (Cyclone asks for up to 4 MB,
  // the usual net.core.rmem_max): a recorder starved of CPU for tens of milliseconds must not
  // lose packets in its socket; with keep-last writers they could not be repaired.
  if (!to.config_xml.empty()) to.config_xml += ',';
  to.config_xml +=
      "<CycloneDDS><Domain id=\"any\"><Internal><SocketReceiveBufferSize "
      "max=\"4MB\"/></Internal></Domain></CycloneDDS>";
  transport::Participant participant(to);
  std::vector<std::unique_ptr<RawReader>> readers;
  nodes::DataWait wait(participant.handle());
  for (const TopicCodec* t : topics) {
    readers.push_back(std::make_unique<RawReader>(participant, t->topic(), t->descriptor(),
                                                  t->TopicQos(), t->RecorderQos()));
    wait.Attach(readers.back()->handle());
  }
  nodes::StatusPublisher status(participant, transport::kRecorderNode);
  // The plant's DONE ends the recording even when dofc/status itself is not recorded.
  const bool status_recorded = FindTopic(transport::kStatusTopic) != nullptr &&
                               std::find(topics.begin(), topics.end(),
                                         FindTopic(transport::kStatusTopic)) != topics.end();
  std::unique_ptr<transport::Reader<dofc_wire_NodeStatus>> status_watch;
  if (!status_recorded) {
    status_watch = std::make_unique<transport::Reader<dofc_wire_NodeStatus>>(participant);
    wait.Attach(status_watch->handle());
  }
  std::vector<dofc_wire_NodeStatus> watched;
  status.Publish(dofc_wire_NODE_STARTING, 0, 0, "waiting for writers");
  RecordingWriter writer(fo, topics);
  Completeness completeness(topics.size());
  const int64_t start_ns = nodes::NowRealtimeNs();
  std::cerr << fmt::format("dofc record: {} topics, domain {} partition '{}', {} encoding, {} "
                           "-> {}\n",
                           topics.size(), run.domain, run.partition, o.encoding,
                           o.compression, fo.path);

  std::vector<uint32_t> sequence(topics.size(), 0);
  std::vector<RawReader::Taken> taken;
  std::vector<QueuedMessage> batch;
  batch.reserve(1024);
  bool ready = false;
  const auto t0 = Clock::now();
  const auto ready_deadline =
      t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.ready_timeout_s));
  auto next_poll = t0;
  bool plant_done = false;
  Clock::time_point drain_until{};
  Clock::time_point last_data = t0;
  std::set<std::string> done_nodes;
  std::string stopped_by = "signal";
  constexpr uint32_t kBatch = 256;

  auto poll_statuses = [&] {
    for (size_t i = 0; i < readers.size(); ++i) {
      TopicCompleteness& c = completeness.at(i);
      c.dds_sample_lost = readers[i]->SampleLostTotal();
      c.dds_sample_rejected = readers[i]->SampleRejectedTotal();
      c.matched_writers = readers[i]->Matched();
    }
  };
  auto take_all = [&] {
    bool any = false;
    for (size_t i = 0; i < readers.size(); ++i) {
      const TopicCodec* codec = topics[i];
      const bool cdr = o.encoding == "cdr";
      while (true) {
        const dds_return_t rc = readers[i]->Take(taken, kBatch);
        if (rc < 0) {
          std::cerr << fmt::format("dofc record: dds_takecdr({}): {}\n", codec->topic(),
                                   dds_strretcode(rc));
          break;
        }
        const auto recv_ns = static_cast<uint64_t>(nodes::NowRealtimeNs());
        for (const RawReader::Taken& s : taken) {
          if (!s.info.valid_data) {
            ++completeness.at(i).invalid;
            continue;
          }
          QueuedMessage m;
          m.topic = static_cast<uint16_t>(i);
          m.sequence = sequence[i]++;
          m.log_time_ns = recv_ns;
          m.publish_time_ns = static_cast<uint64_t>(s.info.source_timestamp);
          SampleFacts facts;
          if (cdr) {
            std::vector<uint8_t> bytes;
            RawReader::AppendSerialized(s.data, bytes);
            m.payload.assign(bytes.begin(), bytes.end());
            if (!codec->Decode(s.data, facts, nullptr)) continue;
          } else if (!codec->Decode(s.data, facts, &m.payload)) {
            continue;
          }
          completeness.Observe(i, s.info.publication_handle, facts);
          if (facts.status_state >= 0) {
            const bool finished = facts.status_state == dofc_wire_NODE_DONE ||
                                  facts.status_state == dofc_wire_NODE_FAILED;
            if (finished) done_nodes.insert(facts.status_name);
            if (facts.status_name == transport::kPlantNode && finished && !plant_done) {
              plant_done = true;
              stopped_by = fmt::format("plant {}", facts.status_state == dofc_wire_NODE_DONE
                                                       ? "NODE_DONE"
                                                       : "NODE_FAILED");
              drain_until = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                               std::chrono::duration<double>(o.drain_s));
            }
            if (facts.status_state == dofc_wire_NODE_FAILED ||
                facts.status_detail.rfind("snapshot", 0) == 0) {
              writer.TriggerSnapshot();
            }
          }
          batch.push_back(std::move(m));
        }
        any = any || !taken.empty();
        if (static_cast<uint32_t>(rc) < kBatch) break;
      }
    }
    if (!batch.empty()) writer.Push(batch);
    if (status_watch && status_watch->Take(watched, 64) > 0) {
      for (const auto& st : watched) {
        const bool finished = st.state == dofc_wire_NODE_DONE || st.state == dofc_wire_NODE_FAILED;
        if (finished) done_nodes.insert(st.name);
        if (finished && std::string(st.name) == transport::kPlantNode && !plant_done) {
          plant_done = true;
          stopped_by = st.state == dofc_wire_NODE_DONE ? "plant NODE_DONE" : "plant NODE_FAILED";
          drain_until = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(o.drain_s));
        }
      }
    }
    return any;
  };

  while (!nodes::StopRequested()) {
    wait.Wait(std::chrono::milliseconds(20));
    const auto now = Clock::now();
    if (take_all()) last_data = now;
    if (g_snapshot.exchange(false)) writer.TriggerSnapshot();
    if (now >= next_poll) {
      next_poll = now + std::chrono::milliseconds(200);
      poll_statuses();
      if (!ready) {
        bool all = true;
        for (size_t i = 0; i < readers.size() && run.pairs >= 0; ++i) {
          if (completeness.at(i).matched_writers < ExpectedWriters(topics[i]->topic(), run.pairs)) {
            all = false;
          }
        }
        if (all || now > ready_deadline) {
          ready = true;
          const char* why = all ? "matched" : "ready timeout: not every writer matched";
          status.Publish(dofc_wire_NODE_READY, 0, 0, why);
          std::cerr << "dofc record: ready (" << why << ")\n";
        }
      }
    }
    if (plant_done) {
      // Until every node said DONE (their final statuses belong in the file) and the data has
      // been quiet for 200 ms, at most drain_s.
      const bool all_done = run.pairs < 0 || done_nodes.size() >= static_cast<size_t>(run.pairs) + 2;
      if (now >= drain_until || (all_done && now - last_data > std::chrono::milliseconds(200))) {
        break;
      }
    }
    if (o.max_duration_s > 0.0 &&
        now - t0 > std::chrono::duration<double>(o.max_duration_s)) {
      stopped_by = "max duration";
      break;
    }
  }
  take_all();
  poll_statuses();
  const int64_t end_ns = nodes::NowRealtimeNs();
  const std::vector<uint64_t> dropped = writer.dropped();
  for (size_t i = 0; i < topics.size(); ++i) completeness.at(i).recorder_dropped = dropped[i];
  // The nodes write their summaries right after DONE: give the plant's a moment to appear.
  if (!o.join_dir.empty() && plant_done) {
    const auto until = Clock::now() + std::chrono::seconds(3);
    while (!fs::exists(fs::path(o.join_dir) / transport::SummaryFileName(transport::kPlantNode)) &&
           Clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  const std::string injected_source = completeness.ReadInjected(o.join_dir, topics);

  json summary;
  summary["encoding"] = o.encoding;
  summary["compression"] = o.compression;
  summary["domain"] = run.domain;
  summary["partition"] = run.partition;
  summary["start_time_ns"] = start_ns;
  summary["end_time_ns"] = end_ns;
  summary["stopped_by"] = stopped_by;
  summary["ready"] = ready;
  summary["injected_source"] = injected_source;
  summary["topics"] = completeness.ToJson(topics, {});
  record::Metadata md{"dofc.recording", {{"summary", summary.dump()}}};
  int rc = 0;
  try {
    writer.Finish(md);
  } catch (const record::RecordError& e) {
    std::cerr << "dofc record: error: " << e.what() << '\n';
    rc = 1;
  }
  summary["topics"] = completeness.ToJson(topics, writer.written());
  summary["files"] = writer.files();
  summary["file"] = writer.files().empty() ? "" : writer.files().back();
  json totals = {{"received", 0}, {"written", 0}, {"lost_in_dds", 0}, {"dropped_by_recorder", 0},
                 {"injected", 0}, {"step_gaps", 0}};
  for (auto& [name, t] : summary["topics"].items()) {
    for (auto& [k, v] : totals.items()) v = v.get<uint64_t>() + t[k].get<uint64_t>();
  }
  summary["totals"] = totals;
  summary["definitions"] =
      "lost_in_dds: Cyclone's sample-lost + sample-rejected statuses of the recorder's readers; "
      "dropped_by_recorder: the recorder's own full buffer; injected: dropped on purpose by "
      "fault injection at the receiving nodes (from their summaries; the recorder itself never "
      "injects); step_gaps: steps missing between consecutive samples of one writer and key "
      "(lost in DDS, never published, or superseded in a keep-last writer history) - compare "
      "with the publishers' counts";
  const fs::path sidecar = fs::path(fo.path).replace_extension(".json");
  std::ofstream(sidecar) << summary.dump(2) << '\n';
  std::cerr << fmt::format("dofc record: {} messages ({}), lost in DDS {}, dropped by the "
                           "recorder {}, injected {}; {}\n",
                           totals["written"].get<uint64_t>(), stopped_by,
                           totals["lost_in_dds"].get<uint64_t>(),
                           totals["dropped_by_recorder"].get<uint64_t>(),
                           totals["injected"].get<uint64_t>(), sidecar.string());
  status.Publish(dofc_wire_NODE_DONE, 0, 0, fmt::format("{} messages", totals["written"].get<uint64_t>()));
  status.Flush(std::chrono::milliseconds(500));
  return rc;
}

}  // namespace dofc::recorder
