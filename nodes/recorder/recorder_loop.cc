#include "recorder/recorder_loop.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string_view>
#include <thread>
#include <utility>

#include "record/record_error.hpp"
#include "transport/node_names.hpp"
#include "transport/topic_names.hpp"

namespace dofc::recorder {
namespace {

namespace fs = std::filesystem;

// A status that triggers a snapshot (snapshot mode): a FAILED one, or one whose detail starts
// with "snapshot".
bool TriggersSnapshot(int state, std::string_view detail) {
  return state == dofc_wire_NODE_FAILED || detail.rfind("snapshot", 0) == 0;
}

using Clock = RecorderLifecycle::Clock;
using nlohmann::json;

constexpr uint32_t kBatch = 256;

// The recorder's transport: the run's domain and partition, and a larger socket receive buffer
// than Linux's default 208 KB (Cyclone asks for up to 4 MB, the usual net.core.rmem_max): a
// recorder starved of CPU for tens of milliseconds must not lose packets in its socket; with
// keep-last writers they could not be repaired.
transport::TransportOptions RecorderTransport(const RecorderOptions& o, const RecorderRun& run) {
  nodes::JoinOptions join;
  join.domain_id = run.domain;
  join.partition = run.partition;
  join.all_interfaces = o.all_interfaces;
  join.interface_address = o.interface_address;
  join.peers = o.peers;
  join.secure_dir = o.secure_dir;
  transport::TransportOptions to = join.transport(transport::kRecorderNode);
  if (!to.config_xml.empty()) to.config_xml += ',';
  to.config_xml +=
      "<CycloneDDS><Domain id=\"any\"><Internal><SocketReceiveBufferSize "
      "max=\"4MB\"/></Internal></Domain></CycloneDDS>";
  return to;
}

// One raw reader per topic, each attached to `wait`.
std::vector<std::unique_ptr<RawReader>> MakeReaders(transport::Participant& participant,
                                                    const std::vector<const TopicCodec*>& topics,
                                                    nodes::DataWait& wait) {
  std::vector<std::unique_ptr<RawReader>> readers;
  for (const TopicCodec* t : topics) {
    readers.push_back(std::make_unique<RawReader>(participant, t->topic(), t->descriptor(),
                                                  t->TopicQos(), t->RecorderQos()));
    wait.Attach(readers.back()->handle());
  }
  return readers;
}

// The sidecar's totals over its topics, and what they mean.
json Totals(const json& topics) {
  json totals = {{"received", 0}, {"written", 0},  {"lost_in_dds", 0}, {"dropped_by_recorder", 0},
                 {"injected", 0}, {"step_gaps", 0}};
  for (auto& [name, t] : topics.items()) {
    for (auto& [k, v] : totals.items()) v = v.get<uint64_t>() + t[k].get<uint64_t>();
  }
  return totals;
}

}  // namespace

RecorderLoop::RecorderLoop(const RecorderOptions& o, const RecorderRun& run,
                           std::vector<const TopicCodec*> topics, RecordingFileOptions file)
    : o_(o),
      run_(run),
      topics_(std::move(topics)),
      path_(file.path),
      participant_(RecorderTransport(o, run)),
      wait_(participant_.handle()),
      readers_(MakeReaders(participant_, topics_, wait_)),
      status_(participant_, transport::kRecorderNode),
      completeness_(topics_.size()),
      sequence_(topics_.size(), 0) {
  // The plant's DONE ends the recording even when dofc/status itself is not recorded.
  const TopicCodec* status_codec = FindTopic(transport::kStatusTopic);
  const bool status_recorded = status_codec != nullptr && std::find(topics_.begin(), topics_.end(),
                                                                    status_codec) != topics_.end();
  if (!status_recorded) {
    status_watch_ = std::make_unique<transport::Reader<dofc_wire_NodeStatus>>(participant_);
    wait_.Attach(status_watch_->handle());
  }
  status_.Publish(dofc_wire_NODE_STARTING, 0, 0, "waiting for writers");
  writer_ = std::make_unique<RecordingWriter>(std::move(file), topics_);
  start_ns_ = nodes::NowRealtimeNs();
  std::cerr << fmt::format(
      "dofc record: {} topics, domain {} partition '{}', {} encoding, {} "
      "-> {}\n",
      topics_.size(), run_.domain, run_.partition, o_.encoding, o_.compression, path_);
  batch_.reserve(1024);
  t0_ = Clock::now();
  lifecycle_ = RecorderLifecycle(run_.pairs,
                                 t0_ + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(o_.ready_timeout_s)),
                                 o_.drain_s);
}

void RecorderLoop::Run(std::atomic<bool>& snapshot) {
  auto next_poll = t0_;
  Clock::time_point last_data = t0_;
  while (!nodes::StopRequested()) {
    wait_.Wait(std::chrono::milliseconds(20));
    const auto now = Clock::now();
    if (TakeAll()) last_data = now;
    if (snapshot.exchange(false)) writer_->TriggerSnapshot();
    if (now >= next_poll) {
      next_poll = now + std::chrono::milliseconds(200);
      PollStatuses();
      CheckReady(now);
    }
    if (lifecycle_.Drained(now, last_data)) break;
    if (o_.max_duration_s > 0.0 && now - t0_ > std::chrono::duration<double>(o_.max_duration_s)) {
      lifecycle_.StopForMaxDuration();
      break;
    }
  }
}

void RecorderLoop::CheckReady(Clock::time_point now) {
  if (lifecycle_.ready()) return;
  std::vector<std::string> names;
  std::vector<uint32_t> matched;
  for (size_t i = 0; i < readers_.size(); ++i) {
    names.emplace_back(topics_[i]->topic());
    matched.push_back(completeness_.at(i).matched_writers);
  }
  if (const char* why = lifecycle_.CheckReady(names, matched, now)) {
    status_.Publish(dofc_wire_NODE_READY, 0, 0, why);
    std::cerr << "dofc record: ready (" << why << ")\n";
  }
}

void RecorderLoop::PollStatuses() {
  for (size_t i = 0; i < readers_.size(); ++i) {
    TopicCompleteness& c = completeness_.at(i);
    c.dds_sample_lost = readers_[i]->SampleLostTotal();
    c.dds_sample_rejected = readers_[i]->SampleRejectedTotal();
    c.matched_writers = readers_[i]->Matched();
  }
}

// Takes every topic's samples into the file and, without a recorded dofc/status, the
// statuses. Returns whether any topic had samples.
bool RecorderLoop::TakeAll() {
  bool any = false;
  for (size_t i = 0; i < readers_.size(); ++i) any = TakeTopic(i) || any;
  if (!batch_.empty()) writer_->Push(batch_);
  if (status_watch_) TakeWatchedStatuses();
  return any;
}

// Topic i's samples, in batches of kBatch, onto batch_; its statuses (dofc/status) to the
// lifecycle, a FAILED or "snapshot…" one also triggering a snapshot.
bool RecorderLoop::TakeTopic(size_t i) {
  const TopicCodec* codec = topics_[i];
  const bool cdr = o_.encoding == "cdr";
  bool any = false;
  while (true) {
    const dds_return_t rc = readers_[i]->Take(taken_, kBatch);
    if (rc < 0) {
      std::cerr << fmt::format("dofc record: dds_takecdr({}): {}\n", codec->topic(),
                               dds_strretcode(rc));
      break;
    }
    const auto recv_ns = static_cast<uint64_t>(nodes::NowRealtimeNs());
    for (const RawReader::Taken& s : taken_) {
      if (!s.info.valid_data) {
        ++completeness_.at(i).invalid;
        continue;
      }
      QueuedMessage m;
      m.topic = static_cast<uint16_t>(i);
      m.sequence = sequence_[i]++;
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
      completeness_.Observe(i, s.info.publication_handle, facts);
      if (facts.status_state >= 0) {
        lifecycle_.ObserveStatus(facts.status_name, facts.status_state, Clock::now());
        if (TriggersSnapshot(facts.status_state, facts.status_detail)) writer_->TriggerSnapshot();
      }
      batch_.push_back(std::move(m));
    }
    any = any || !taken_.empty();
    if (static_cast<uint32_t>(rc) < kBatch) break;
  }
  return any;
}

void RecorderLoop::TakeWatchedStatuses() {
  if (status_watch_->Take(watched_, 64) <= 0) return;
  // dofc/status is not recorded (--topics): its statuses still drive the lifecycle and the
  // snapshot trigger, as RecorderOptions documents.
  for (const auto& st : watched_) {
    lifecycle_.ObserveStatus(st.name, st.state, Clock::now());
    if (TriggersSnapshot(st.state, st.detail)) writer_->TriggerSnapshot();
  }
}

int RecorderLoop::Finish() {
  TakeAll();
  PollStatuses();
  const int64_t end_ns = nodes::NowRealtimeNs();
  const std::vector<uint64_t> dropped = writer_->dropped();
  for (size_t i = 0; i < topics_.size(); ++i) completeness_.at(i).recorder_dropped = dropped[i];
  // The nodes write their summaries right after DONE: give the plant's a moment to appear.
  if (!o_.join_dir.empty() && lifecycle_.plant_done()) {
    const auto until = Clock::now() + std::chrono::seconds(3);
    while (!fs::exists(fs::path(o_.join_dir) / transport::SummaryFileName(transport::kPlantNode)) &&
           Clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  const std::string injected_source = completeness_.ReadInjected(o_.join_dir, topics_);

  json summary;
  summary["encoding"] = o_.encoding;
  summary["compression"] = o_.compression;
  summary["domain"] = run_.domain;
  summary["partition"] = run_.partition;
  summary["start_time_ns"] = start_ns_;
  summary["end_time_ns"] = end_ns;
  summary["stopped_by"] = lifecycle_.stopped_by();
  summary["ready"] = lifecycle_.ready();
  summary["injected_source"] = injected_source;
  summary["topics"] = completeness_.ToJson(topics_, {});
  record::Metadata md{"dofc.recording", {{"summary", summary.dump()}}};
  int rc = 0;
  try {
    writer_->Finish(md);
  } catch (const record::RecordError& e) {
    std::cerr << "dofc record: error: " << e.what() << '\n';
    rc = 1;
  }
  summary["topics"] = completeness_.ToJson(topics_, writer_->written());
  summary["files"] = writer_->files();
  summary["file"] = writer_->files().empty() ? "" : writer_->files().back();
  const json totals = Totals(summary["topics"]);
  summary["totals"] = totals;
  summary["definitions"] =
      "lost_in_dds: Cyclone's sample-lost + sample-rejected statuses of the recorder's readers; "
      "dropped_by_recorder: the recorder's own full buffer; injected: dropped on purpose by "
      "fault injection at the receiving nodes (from their summaries; the recorder itself never "
      "injects); step_gaps: steps missing between consecutive samples of one writer and key, "
      "and at a key's start or end against the other keys of its writer (the plant's sensor "
      "writer: one key per station) (lost in DDS, never published, or superseded in a keep-last "
      "writer history) - compare with the publishers' counts";
  const fs::path sidecar = fs::path(path_).replace_extension(".json");
  std::ofstream(sidecar) << summary.dump(2) << '\n';
  std::cerr << fmt::format(
      "dofc record: {} messages ({}), lost in DDS {}, dropped by the "
      "recorder {}, injected {}; {}\n",
      totals["written"].get<uint64_t>(), lifecycle_.stopped_by(),
      totals["lost_in_dds"].get<uint64_t>(), totals["dropped_by_recorder"].get<uint64_t>(),
      totals["injected"].get<uint64_t>(), sidecar.string());
  status_.Publish(dofc_wire_NODE_DONE, 0, 0,
                  fmt::format("{} messages", totals["written"].get<uint64_t>()));
  status_.Flush(std::chrono::milliseconds(500));
  return rc;
}

}  // namespace dofc::recorder
