#pragma once

#include <cstddef>
#include <cstdint>

namespace dofc::record {

/// CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320, as zlib and the MCAP spec use),
/// slicing-by-8. Start with `crc = 0` for a new checksum and pass the previous result to
/// continue over more data: Crc32(Crc32(0, a), b) == Crc32 of a followed by b.
/// `data` may be null only when `size` is 0.
uint32_t Crc32(uint32_t crc, const void* data, size_t size);

}  // namespace dofc::record
