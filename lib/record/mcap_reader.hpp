#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "record/byte_io.hpp"
#include "record/mcap_types.hpp"

namespace dofc::record {

/// How McapReader treats a file. Defaults: use a summary that is complete enough, verify every
/// CRC, stop at the first corrupt chunk, the documented allocation limits.
struct ReaderOptions {
  /// Take the info from the summary section when it has everything (a Statistics record, every
  /// channel and schema, every metadata/attachment index). false: always scan the data section
  /// linearly. Default true.
  bool use_summary = true;
  /// Check chunk and attachment CRCs, the summary CRC and (when scanning for the info) the
  /// data-section CRC. Default true.
  bool verify_crcs = true;
  /// A corrupt chunk (CRC mismatch, bad compression) is skipped and listed in
  /// RecordingInfo::bad_chunks instead of throwing. Default false.
  bool skip_bad_chunks = false;
  /// Longest record content read into memory [bytes]. Default kDefaultMaxRecordBytes (1 GiB).
  uint64_t max_record_bytes = kDefaultMaxRecordBytes;
  /// Largest chunk decompressed [bytes]. Default kDefaultMaxChunkBytes (256 MiB).
  uint64_t max_chunk_bytes = kDefaultMaxChunkBytes;
};

/// A chunk the reader could not use and why.
struct BadChunk {
  uint64_t offset = 0;
  std::string reason;
};

/// What a recording holds, from its summary or from a linear scan of its data section.
struct RecordingInfo {
  std::string profile;  ///< Header profile
  std::string library;  ///< Header library
  std::map<uint16_t, Schema> schemas;
  std::map<uint16_t, Channel> channels;
  Statistics statistics;
  std::vector<ChunkIndex> chunk_indexes;  ///< from the summary; rebuilt by a scan
  std::vector<Metadata> metadata;
  std::vector<AttachmentInfo> attachments;
  /// true: the info came from the summary section alone (no data-section scan was needed).
  bool from_summary = false;
  /// The file has a summary section (footer summary_start != 0).
  bool has_summary = false;
  /// Why a present summary was not enough and the data section was scanned (e.g. "no
  /// Statistics record"); empty when the summary was used or there was none.
  std::string summary_gaps;
  /// The data section ended early (crash, SIGKILL, disk full): no Data End record. Everything
  /// up to `valid_end_offset` (the end of the last complete record) was read.
  bool truncated = false;
  uint64_t valid_end_offset = 0;
  std::string truncation;            ///< why the scan stopped early; empty when complete
  std::vector<BadChunk> bad_chunks;  ///< only with skip_bad_chunks
  /// Records with opcodes the spec does not define, skipped (spec: readers must ignore them).
  uint64_t unknown_records = 0;
  /// Messages outside any chunk (a scan counts them; 0 when read from the summary).
  uint64_t unchunked_messages = 0;
  uint64_t file_size = 0;
};

/// Reads an MCAP file written by McapWriter or by any spec-conforming writer: chunked or not
/// (or both), none/zstd/lz4, with or without message indexes, chunk indexes, statistics,
/// summary offsets, repeated schemas and channels, record padding, attachments, metadata and
/// records of unknown opcodes (skipped). The summary is an optimisation, never the only
/// source: the info comes from it only when it has everything (Statistics, every channel and
/// schema, every metadata and attachment), otherwise from a linear scan of the data section
/// (chunks decompressed). Messages are always read by a scan of the data section, so messages
/// outside chunks are read alongside chunked ones. A file without footer (a recorder that
/// crashed) is read up to its last complete record. Every length is checked against the bytes
/// left in the file and against the limits of ReaderOptions before anything is allocated.
/// Throws RecordError (file, offset, what) for bad magic, CRC mismatches, records that
/// contradict their lengths and lengths beyond the limits.
class McapReader {
 public:
  /// Reads the info. `source` must outlive the reader.
  /// @throws RecordError if the file is not MCAP or a CRC/record/limit check fails.
  explicit McapReader(const Source& source, ReaderOptions options = {});

  const RecordingInfo& info() const { return info_; }

  /// Called for each message in file order with its channel.
  using MessageCallback = std::function<void(const MessageView&, const Channel&)>;
  /// Visits every message of the data section in file order (chunked and unchunked).
  /// @throws RecordError as the constructor (a message on a channel never defined included).
  void ReadMessages(const MessageCallback& callback) const;

 private:
  // Reads the footer and the summary into info_; returns false when there is none.
  bool ReadSummary();
  // Scans the data section; fills `info` and calls `callback` (may be null) for messages.
  void Scan(RecordingInfo& info, const MessageCallback* callback, bool check_data_crc) const;

  const Source& source_;
  ReaderOptions options_;
  RecordingInfo info_;
  uint64_t data_end_ = 0;  // where the data section ends at the latest (summary start or EOF)
};

}  // namespace dofc::record
