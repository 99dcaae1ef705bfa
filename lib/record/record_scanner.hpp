#pragma once
// Reads the records of an MCAP Source one after another through a read-ahead window, every
// length checked against the bytes left and a limit before anything is allocated (internal to
// dofc::record; used by McapReader and RecoverMcap).

#include <cstddef>
#include <cstdint>
#include <vector>

#include "record/byte_io.hpp"

namespace dofc::record {

class RecordScanner {
 public:
  /// `max_record_bytes`: the longest record content Content() may return. `window_bytes`: how
  /// much is read ahead at once (default 4 MiB).
  RecordScanner(const Source& source, uint64_t max_record_bytes,
                size_t window_bytes = size_t{4} << 20);

  /// What is at a position, for a section that ends at `end`.
  enum class Prefix {
    kOk,        ///< a prefix whose content fits before `end` and within the limit
    kEnd,       ///< pos == end
    kPartial,   ///< fewer than 9 bytes left
    kPastEnd,   ///< the length runs past `end`
    kTooLarge,  ///< the length fits but exceeds max_record_bytes
  };
  /// Reads the opcode and content length at `pos` (they are set for kOk/kPastEnd/kTooLarge).
  Prefix ReadPrefix(uint64_t pos, uint64_t end, uint8_t& op, uint64_t& length);
  /// `size` bytes at `offset`; valid until the next call. @throws RecordError past the file.
  const uint8_t* Bytes(uint64_t offset, size_t size);

  uint64_t max_record_bytes() const { return max_record_bytes_; }
  const Source& source() const { return source_; }

 private:
  const Source& source_;
  uint64_t max_record_bytes_;
  size_t window_bytes_;
  std::vector<uint8_t> window_;
  uint64_t window_start_ = 0;
  std::vector<uint8_t> large_;
};

}  // namespace dofc::record
