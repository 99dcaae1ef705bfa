#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "record/byte_io.hpp"
#include "record/mcap_writer.hpp"
#include "recorder/topic_codec.hpp"

namespace dofc::recorder {

/// Where and how the recorder writes. Every field has a default.
struct RecordingFileOptions {
  std::string path = "recording.mcap";  ///< With splitting: <stem>_000.mcap, <stem>_001.mcap…
  /// Chunking and compression (default zstd, 1 MiB). With `mcap.chunk_duration_ns` > 0 the
  /// writer thread also closes a chunk that has been open that long by the steady clock (when
  /// no message arrives to close it), and each closed chunk is handed to the OS at once.
  record::WriterOptions mcap;
  /// "protobuf" (default: decodable by mcap cat/Foxglove/@mcap/core) or "cdr" (the DDS bytes).
  std::string encoding = "protobuf";
  uint64_t split_size_bytes = 0;  ///< Start a new file past this size; 0 = never (default).
  double split_duration_s = 0.0;  ///< Start a new file after this much log time; 0 = never.
  /// > 0: snapshot mode: keep only the last `snapshot_s` seconds in memory and write them to
  /// <stem>-snapshot-<n>.mcap on TriggerSnapshot(). Default 0 (record everything).
  double snapshot_s = 0.0;
  /// Messages waiting for the writer thread, at most this many bytes. When it is full, Push
  /// waits for room up to `block_s` (the DDS side stops taking, so reliable writers are flow-
  /// controlled by DDS instead of anything being dropped), then drops and counts what does not
  /// fit. Default 512 MiB.
  size_t buffer_bytes = size_t{512} << 20;
  /// How long Push may wait for room [s]. Default 2.
  double block_s = 2.0;
};

/// One message on its way to the file.
struct QueuedMessage {
  uint16_t topic = 0;  ///< index into the topic list given to RecordingWriter
  uint32_t sequence = 0;
  uint64_t log_time_ns = 0;
  uint64_t publish_time_ns = 0;
  std::string payload;
};

/// The recorder's file side: a bounded queue and a writer thread that encodes nothing (the
/// payload is ready) and owns the McapWriter, so disk stalls and compression never block the
/// DDS side; file splitting and the snapshot ring live here.
class RecordingWriter {
 public:
  /// Opens the first file (not in snapshot mode) and starts the thread.
  /// @throws record::RecordError if the file cannot be created.
  RecordingWriter(RecordingFileOptions options, std::vector<const TopicCodec*> topics);
  ~RecordingWriter();  ///< Finish() if not done (errors swallowed).
  RecordingWriter(const RecordingWriter&) = delete;
  RecordingWriter& operator=(const RecordingWriter&) = delete;

  /// Moves `batch` into the queue (cleared), waiting up to block_s for room; messages that still
  /// do not fit are dropped and counted in dropped()[topic]. Thread-safe against the writer
  /// thread.
  void Push(std::vector<QueuedMessage>& batch);
  /// Snapshot mode: write the ring to a new file soon (async-signal-unsafe; call from the loop).
  /// Outside snapshot mode (snapshot_s <= 0) everything is being written already: ignored.
  void TriggerSnapshot();
  /// Writes everything queued, then `metadata` into the current file, closes it and stops the
  /// thread. @throws record::RecordError from the last write or close.
  void Finish(const record::Metadata& metadata);

  /// Per topic: messages dropped because the buffer was full.
  std::vector<uint64_t> dropped() const;
  /// Per topic: messages written to files (in snapshot mode: in snapshots).
  std::vector<uint64_t> written() const;
  /// Files written so far (complete ones and the open one).
  std::vector<std::string> files() const;
  /// The writer thread's error, if it stopped on one (empty otherwise).
  std::string error() const;

 private:
  void Run();
  void OpenFile(const std::string& path);
  void CloseFile(const record::Metadata* metadata);
  void WriteOne(const QueuedMessage& m);
  // Closes the open chunk once it is ChunkAge() old (writer thread).
  void CloseOldChunk();
  std::chrono::steady_clock::duration ChunkAge() const;
  std::string NextSplitPath();

  RecordingFileOptions options_;
  std::vector<const TopicCodec*> topics_;
  std::vector<record::Schema> schemas_;  // one per topic (id = index + 1)

  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::condition_variable room_;  // the writer thread took messages out
  std::deque<QueuedMessage> queue_;
  size_t queued_bytes_ = 0;
  bool stop_ = false;
  bool snapshot_requested_ = false;
  std::vector<uint64_t> dropped_;
  std::vector<uint64_t> written_;
  std::vector<std::string> files_;
  std::string error_;

  // Writer thread only.
  std::unique_ptr<record::FileSink> sink_;
  std::unique_ptr<record::McapWriter> writer_;
  uint64_t file_start_ns_ = 0;
  // When the open chunk received its first message (steady clock); empty: no open chunk.
  std::optional<std::chrono::steady_clock::time_point> chunk_since_;
  int split_index_ = 0;
  int snapshot_index_ = 0;
  std::deque<QueuedMessage> ring_;
  std::thread thread_;
  bool finished_ = false;
};

}  // namespace dofc::recorder
