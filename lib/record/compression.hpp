#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "record/mcap_types.hpp"

namespace dofc::record {

/// Compresses `size` bytes into `out` (replaced): zstd (single frame, `level`, default 1: the
/// recorder must keep up with the network) or LZ4 frame format (`level` ignored, fast mode);
/// kNone copies. @throws RecordError(name) if the library reports an error.
void Compress(Compression c, const uint8_t* data, size_t size, std::vector<uint8_t>& out, int level,
              const std::string& name);

/// Decompresses `size` bytes into `out` (resized to exactly `uncompressed_size`).
/// @throws RecordError(file, offset, …) naming the compression if the data is corrupt or does
/// not decompress to `uncompressed_size` bytes.
void Decompress(Compression c, const uint8_t* data, size_t size, uint64_t uncompressed_size,
                std::vector<uint8_t>& out, const std::string& file, uint64_t offset);

}  // namespace dofc::record
