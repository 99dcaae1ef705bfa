#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

namespace dofc::record {

/// A recording cannot be read or written: bad magic, a record that runs past the end of the
/// file, a CRC mismatch, an unknown compression, an I/O error. The message names the file, the
/// byte offset of the record concerned, what is wrong and what to do, e.g.
/// "run.mcap: offset 4242: chunk CRC mismatch (stored 0x1a2b3c4d, computed 0x00ff00ff); the
/// chunk is corrupt: `dofc bag recover run.mcap` keeps the intact chunks".
class RecordError : public std::runtime_error {
 public:
  /// @param file path (or a name for an in-memory source); @param offset byte offset in it.
  RecordError(const std::string& file, uint64_t offset, const std::string& what);
  /// An error not tied to an offset (open, create, write).
  RecordError(const std::string& file, const std::string& what);

  const std::string& file() const { return file_; }
  /// Byte offset of the record concerned; UINT64_MAX when there is none.
  uint64_t offset() const { return offset_; }

 private:
  std::string file_;
  uint64_t offset_;
};

}  // namespace dofc::record
