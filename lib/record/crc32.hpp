#pragma once

#include <cstddef>
#include <cstdint>

namespace dofc::record {

/// CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320, as the MCAP spec uses), computed by
/// zlib. Start with `crc = 0` for a new checksum and pass the previous result to
/// continue over more data: Crc32(Crc32(0, a), b) == Crc32 of a followed by b.
/// `data` may be null only when `size` is 0.
uint32_t Crc32(uint32_t crc, const void* data, size_t size);

/// The CRC of a followed by b from their CRCs and b's length: Crc32Combine(Crc32(0, a),
/// Crc32(0, b), |b|) == Crc32(Crc32(0, a), b). Lets the writer reuse a chunk's CRC.
uint32_t Crc32Combine(uint32_t crc_a, uint32_t crc_b, uint64_t size_b);

}  // namespace dofc::record
