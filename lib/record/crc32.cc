#include "record/crc32.hpp"

#include <zlib.h>

namespace dofc::record {

// zlib's CRC-32 is the same polynomial and convention as MCAP's and runs at several GB/s
// (about 2.7x a portable slicing-by-8 table on the development machine), so the recorder's
// chunk and data-section CRCs stay well below the cost of compression.
uint32_t Crc32(uint32_t crc, const void* data, size_t size) {
  if (size == 0) return crc;
  return static_cast<uint32_t>(crc32_z(crc, static_cast<const Bytef*>(data), size));
}

uint32_t Crc32Combine(uint32_t crc_a, uint32_t crc_b, uint64_t size_b) {
  return static_cast<uint32_t>(crc32_combine64(crc_a, crc_b, static_cast<z_off64_t>(size_b)));
}

}  // namespace dofc::record
