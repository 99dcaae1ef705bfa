#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "record/byte_io.hpp"
#include "record/mcap_types.hpp"

namespace dofc::record {

/// How McapWriter lays out a file. Every field has a default that suits the recorder.
struct WriterOptions {
  /// Chunk compression. Default zstd: ~3-10x smaller on dofc data at level 1, fast enough to
  /// keep up with loopback DDS rates.
  Compression compression = Compression::kZstd;
  /// zstd level (ignored for lz4/none). Default 1 (fastest standard level).
  int compression_level = 1;
  /// A chunk is closed once its uncompressed records reach this many bytes. Default 1 MiB:
  /// bounds what a crash can lose to one chunk and what a reader must decompress at once.
  uint64_t chunk_size_bytes = uint64_t{1} << 20;
  /// A chunk is also closed once the log times of its messages span this long [ns] (0: only
  /// by size). Default 0; the recorder sets it from `--chunk-ms` and also closes a chunk that
  /// has been open that long by the clock (RecordingWriter), so a crash loses at most that
  /// window.
  uint64_t chunk_duration_ns = 0;
  /// Header profile. Default "" (no ROS profile: the channels are DDS topics).
  std::string profile;
  /// Header library string. Default "dofc-record".
  std::string library = "dofc-record";
  /// Compute chunk CRCs and the data-section and summary CRCs. Default true (0 = "none" if off).
  bool compute_crcs = true;
  /// Sink::Flush() after every chunk, so a process killed later loses nothing before it.
  /// Default true.
  bool flush_each_chunk = true;
};

/// Writes one MCAP file: magic, Header, Schema and Channel records (data section, before any
/// message that uses them), messages in compressed Chunks each followed by its Message Index
/// records, Metadata, Data End (data-section CRC), the summary section (Schemas, Channels,
/// Statistics, Chunk Indexes, Metadata Indexes), Summary Offsets, Footer, magic.
/// Until Close() the file is a valid truncated MCAP up to the last flushed chunk. The Chunk
/// Indexes wait for the summary in an unnamed temporary file (tmpfile(3), ~130 B a chunk), not in
/// memory, so a writer's memory does not grow with the recording.
/// Not thread-safe. Throws RecordError from the sink, or the temporary file, on I/O errors.
class McapWriter {
 public:
  /// Writes the magic and the Header. `sink` must outlive the writer.
  explicit McapWriter(Sink& sink, WriterOptions options = {});
  /// Does not Close(): a writer destroyed without Close() leaves a crash-like file (readable
  /// up to the last chunk, recoverable).
  ~McapWriter() = default;
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  /// Adds a schema; returns its id (1, 2, …). The record is written at once.
  uint16_t AddSchema(const std::string& name, const std::string& encoding,
                     const std::vector<uint8_t>& data);
  /// Adds a channel on `schema_id` (0: schemaless); returns its id (0, 1, …).
  /// @throws std::invalid_argument for an unknown schema id.
  uint16_t AddChannel(const std::string& topic, const std::string& message_encoding,
                      uint16_t schema_id, const std::map<std::string, std::string>& metadata = {});
  /// Appends one message to the current chunk (closing the chunk when it is full).
  /// Times in ns since the epoch. @throws std::invalid_argument for an unknown channel.
  void Write(uint16_t channel_id, uint32_t sequence, uint64_t log_time_ns, uint64_t publish_time_ns,
             const uint8_t* data, size_t size);
  /// Writes a Metadata record (data section) and indexes it in the summary.
  void AddMetadata(const Metadata& metadata);
  /// Writes an Attachment record (data section, with its CRC) and indexes it in the summary.
  void AddAttachment(uint64_t log_time_ns, uint64_t create_time_ns, const std::string& name,
                     const std::string& media_type, const uint8_t* data, size_t size);
  /// Closes the current chunk, if any, and flushes the sink.
  void FlushChunk();
  /// Writes everything that is left: chunk, Data End, summary, footer, magic; flushes.
  /// Idempotent; nothing may be written after it.
  void Close();

  /// Bytes in the file so far plus the open chunk's uncompressed bytes.
  uint64_t bytes_written() const { return sink_.Position() + chunk_.size(); }
  /// Counts so far (what the summary's Statistics record will say).
  const Statistics& statistics() const;
  const std::vector<Schema>& schemas() const { return schemas_; }
  const std::vector<Channel>& channels() const { return channels_; }
  bool closed() const { return closed_; }
  /// True while messages wait in the open chunk (not yet handed to the sink).
  bool chunk_open() const { return !chunk_.empty(); }

 private:
  void Emit(const void* data, size_t size);
  void Emit(const std::vector<uint8_t>& bytes) { Emit(bytes.data(), bytes.size()); }
  // Keeps one serialized Chunk Index record for the summary; appends all of them to `summary`.
  void KeepChunkIndex(const std::vector<uint8_t>& record);
  void AppendChunkIndexes(std::vector<uint8_t>& summary);

  Sink& sink_;
  WriterOptions options_;
  uint32_t data_crc_ = 0;
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  mutable Statistics stats_;              // channel_message_counts filled by statistics()
  std::vector<uint64_t> channel_counts_;  // per channel id: the hot path avoids the map
  // The summary's Chunk Index records (~130 B a chunk), serialized as each chunk closes and kept
  // until Close in an unnamed temporary file (tmpfile(3)), so that the writer's memory does not
  // grow with the recording; in chunk_index_records_ only if no temporary file could be made.
  struct FileCloser {
    void operator()(std::FILE* f) const { std::fclose(f); }
  };
  std::unique_ptr<std::FILE, FileCloser> chunk_index_file_;
  std::vector<uint8_t> chunk_index_records_;
  struct MetadataIndex {
    uint64_t offset, length;
    std::string name;
  };
  std::vector<MetadataIndex> metadata_indexes_;
  std::vector<AttachmentInfo> attachment_indexes_;
  // The open chunk: uncompressed records, its time range, and per channel (log time, offset).
  std::vector<uint8_t> chunk_;
  uint64_t chunk_start_ns_ = 0;
  uint64_t chunk_end_ns_ = 0;
  std::vector<std::vector<std::pair<uint64_t, uint64_t>>> chunk_index_;
  std::vector<uint8_t> scratch_;
  std::vector<uint8_t> compressed_;
  bool closed_ = false;
};

}  // namespace dofc::record
