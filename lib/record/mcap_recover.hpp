#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "record/byte_io.hpp"
#include "record/mcap_reader.hpp"
#include "record/mcap_writer.hpp"

namespace dofc::record {

/// A stretch of the input that RecoverMcap left out.
struct SkippedRecord {
  uint64_t offset = 0;  ///< where it starts
  uint64_t length = 0;  ///< bytes left out
  std::string kind;     ///< "Chunk", "Metadata", … or "unparsable bytes" (a resynchronisation)
  std::string reason;
};

/// What RecoverMcap salvaged and what it left out.
struct RecoverResult {
  uint64_t messages = 0;         ///< messages written to the output
  uint64_t chunks_kept = 0;      ///< chunks whose CRC (or decompression) checked
  uint64_t chunks_dropped = 0;   ///< chunks left out (CRC mismatch, corrupt compression, …)
  uint64_t records_skipped = 0;  ///< damaged records left out (chunks included)
  uint64_t bytes_skipped = 0;    ///< input bytes left out (damaged records and resyncs)
  uint64_t resyncs = 0;          ///< times the scan searched for the next valid record
  /// Intact records whose length was corrupt (too long): read up to the end of their fields.
  uint64_t lengths_repaired = 0;
  uint64_t unknown_channel_messages = 0;  ///< messages left out: their channel is lost
  uint64_t schemas = 0, channels = 0, metadata = 0, attachments = 0;  ///< written
  std::vector<SkippedRecord> skipped;  ///< each stretch left out, in file order
  bool input_truncated = false;
  std::string truncation;          ///< how the input's data section ended early
  uint64_t input_valid_bytes = 0;  ///< where the scan stopped
  bool summary_used = false;       ///< the input's summary (CRC intact) supplied schemas/channels
};

/// Salvages a truncated or damaged MCAP file into a complete one. Scans the data section record
/// by record (ignoring the summary, except that an intact one, by its CRC, supplies the schema
/// and channel records when the data section's copies are damaged); keeps every schema, channel,
/// metadata and attachment record that parses (attachments: whose CRC checks) and the messages
/// of every chunk whose CRC (or, without CRC, decompression) checks, plus messages outside
/// chunks; skips a damaged record whose length still leads to a valid record, and otherwise
/// resynchronises by searching byte by byte for the next valid record; counts what it left out.
/// Writes a fresh file (new indexes and summary) through `options`; ids are renumbered in order
/// of appearance. Every length is bounded by the file and by `limits` before allocation.
/// @throws RecordError (file, offset) if the input is not MCAP, if nothing could be salvaged
/// (no message and the input damaged or truncated: the offset is where the readable data
/// ended), or if the output fails. The output sink may hold a partial file then: remove it.
RecoverResult RecoverMcap(const Source& input, Sink& output, const WriterOptions& options = {},
                          const ReaderOptions& limits = {});

}  // namespace dofc::record
