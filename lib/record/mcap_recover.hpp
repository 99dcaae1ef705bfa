#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "record/byte_io.hpp"
#include "record/mcap_reader.hpp"
#include "record/mcap_writer.hpp"

namespace dofc::record {

/// What RecoverMcap salvaged.
struct RecoverResult {
  uint64_t messages = 0;      ///< messages written to the output
  uint64_t chunks_read = 0;   ///< intact chunks of the input
  std::vector<BadChunk> bad_chunks;  ///< corrupt chunks left out
  bool input_truncated = false;
  std::string truncation;     ///< why the input's data section ended early
  uint64_t input_valid_bytes = 0;
};

/// Rewrites a possibly truncated or partly corrupt MCAP file as a complete one: scans the
/// input linearly (ignoring any summary), keeps every schema, channel, metadata record and the
/// messages of every intact chunk (corrupt ones are skipped and listed), and writes them with
/// a fresh summary through `options`. Channel and schema ids are renumbered in order of
/// appearance. @throws RecordError if the input is not MCAP at all or the output fails.
RecoverResult RecoverMcap(const Source& input, Sink& output, const WriterOptions& options = {});

}  // namespace dofc::record
