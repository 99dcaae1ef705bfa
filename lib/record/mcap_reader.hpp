#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "record/byte_io.hpp"
#include "record/mcap_types.hpp"

namespace dofc::record {

/// How McapReader treats a file. Defaults: trust a present summary, verify every CRC, stop at
/// the first corrupt chunk.
struct ReaderOptions {
  /// Read the info from the summary section when the file has one. false: always scan the data
  /// section linearly (what `dofc bag recover` does). Default true.
  bool use_summary = true;
  /// Check chunk CRCs, the summary CRC and (when scanning) the data-section CRC. Default true.
  bool verify_crcs = true;
  /// A corrupt chunk (CRC mismatch, bad compression) is skipped and listed in
  /// RecordingInfo::bad_chunks instead of throwing. Default false.
  bool skip_bad_chunks = false;
};

/// A chunk the reader could not use and why.
struct BadChunk {
  uint64_t offset = 0;
  std::string reason;
};

/// What a recording holds, from its summary or from a linear scan.
struct RecordingInfo {
  std::string profile;  ///< Header profile
  std::string library;  ///< Header library
  std::map<uint16_t, Schema> schemas;
  std::map<uint16_t, Channel> channels;
  Statistics statistics;
  std::vector<ChunkIndex> chunk_indexes;  ///< from the summary; rebuilt by a scan
  std::vector<Metadata> metadata;
  bool from_summary = false;  ///< true: a complete file read through its summary
  /// The data section ended early (crash, SIGKILL, disk full): no Data End record. Everything
  /// up to `valid_end_offset` (the end of the last complete record) was read.
  bool truncated = false;
  uint64_t valid_end_offset = 0;
  std::string truncation;  ///< why the scan stopped early; empty when complete
  std::vector<BadChunk> bad_chunks;  ///< only with skip_bad_chunks
  uint64_t file_size = 0;
};

/// Reads an MCAP file written by McapWriter or by any spec-conforming writer (chunked or not,
/// none/zstd/lz4). A complete file is opened through its footer and summary; a file without
/// one (a recorder that crashed) is scanned linearly from the start up to the last complete
/// record, so every fully written chunk is usable. Throws RecordError (file, offset, what) for
/// bad magic, CRC mismatches and records that contradict their lengths.
class McapReader {
 public:
  /// Reads the info. `source` must outlive the reader.
  /// @throws RecordError if the file is not MCAP or a CRC/record check fails.
  explicit McapReader(const Source& source, ReaderOptions options = {});

  const RecordingInfo& info() const { return info_; }

  /// Called for each message in file order with its channel.
  using MessageCallback = std::function<void(const MessageView&, const Channel&)>;
  /// Visits every message (through the chunk indexes when the summary was used, else by a
  /// linear scan). @throws RecordError as the constructor.
  void ReadMessages(const MessageCallback& callback) const;

 private:
  bool ReadSummary();
  // Scans records from after the magic; fills info_ when `collect`, calls `callback` (may be
  // empty) for messages.
  void Scan(RecordingInfo& info, const MessageCallback* callback) const;
  // Decompresses and checks one chunk (content = after the 9-byte prefix), visits its records.
  // Returns false (and notes it) if it was corrupt and skip_bad_chunks is set.
  bool ReadChunk(uint64_t offset, const uint8_t* content, size_t size,
                 const MessageCallback* callback, RecordingInfo& info) const;
  void HandleMessage(const MessageView& m, uint64_t offset, const MessageCallback* callback,
                     RecordingInfo& info) const;

  const Source& source_;
  ReaderOptions options_;
  RecordingInfo info_;
};

}  // namespace dofc::record
