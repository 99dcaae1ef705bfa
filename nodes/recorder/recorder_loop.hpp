#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "recorder/completeness.hpp"
#include "recorder/raw_reader.hpp"
#include "recorder/recorder_lifecycle.hpp"
#include "recorder/recorder_node.hpp"
#include "recorder/recorder_setup.hpp"
#include "recorder/recording_writer.hpp"
#include "recorder/topic_codec.hpp"
#include "testbed/node_common.hpp"

namespace dofc::recorder {

/// The recorder node on its run: one raw reader per recorded topic (plus a status reader when
/// dofc/status is not recorded: the plant's DONE ends the recording either way), its status,
/// the recording file (RecordingWriter) and the completeness counts. Run takes every sample
/// into the file until the end (RecorderLifecycle), a signal or the maximum duration; Finish
/// closes the file and writes the sidecar JSON (<stem>.json: counts and losses per topic).
class RecorderLoop {
 public:
  /// Joins the run (a 4 MB socket receive buffer), creates the readers, says STARTING and
  /// opens the recording.
  /// @param topics the recorded topics (SelectTopics), in the file's topic order.
  /// @throws std::invalid_argument if the security material is missing; transport::
  ///   TransportError if DDS refuses an entity; record::RecordError if the file cannot be
  ///   opened.
  RecorderLoop(const RecorderOptions& options, const RecorderRun& run,
               std::vector<const TopicCodec*> topics, RecordingFileOptions file);
  RecorderLoop(const RecorderLoop&) = delete;
  RecorderLoop& operator=(const RecorderLoop&) = delete;

  /// Records until the drain after the plant's DONE or FAILED is over, SIGINT/SIGTERM, or
  /// options.max_duration_s. `snapshot` (set by SIGUSR1) is taken and cleared at each pass.
  void Run(std::atomic<bool>& snapshot);
  /// Takes what is left, closes the file, writes the sidecar, prints the totals and says
  /// DONE. Returns 0, or 1 if the file could not be finished (the error on stderr).
  int Finish();

 private:
  bool TakeAll();
  bool TakeTopic(size_t i);
  void TakeWatchedStatuses();
  void PollStatuses();
  void CheckReady(RecorderLifecycle::Clock::time_point now);

  const RecorderOptions& o_;
  const RecorderRun run_;
  const std::vector<const TopicCodec*> topics_;
  const std::string path_;
  transport::Participant participant_;
  nodes::DataWait wait_;
  std::vector<std::unique_ptr<RawReader>> readers_;
  nodes::StatusPublisher status_;
  // A status reader of its own when dofc/status is not recorded.
  std::unique_ptr<transport::Reader<dofc_wire_NodeStatus>> status_watch_;
  std::vector<dofc_wire_NodeStatus> watched_;
  std::unique_ptr<RecordingWriter> writer_;
  Completeness completeness_;
  int64_t start_ns_ = 0;
  RecorderLifecycle::Clock::time_point t0_;
  RecorderLifecycle lifecycle_{-1, {}, 0.0};
  std::vector<uint32_t> sequence_;
  std::vector<RawReader::Taken> taken_;
  std::vector<QueuedMessage> batch_;
};

}  // namespace dofc::recorder
