#pragma once
// Little-endian encoding and bounds-checked decoding of MCAP record fields (internal to
// dofc::record; not installed API).

#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "record/mcap_types.hpp"
#include "record/record_error.hpp"

namespace dofc::record::codec {

/// Appends fields to a byte vector.
class ByteWriter {
 public:
  explicit ByteWriter(std::vector<uint8_t>& out) : out_(out) {}
  template <class T>
  void Int(T v) {
    static_assert(std::is_integral_v<T>);
    uint8_t b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));  // the host is little-endian (static_assert in crc32.cc)
    out_.insert(out_.end(), b, b + sizeof(T));
  }
  void Bytes(const void* data, size_t size) {
    const auto* p = static_cast<const uint8_t*>(data);
    out_.insert(out_.end(), p, p + size);
  }
  void String(std::string_view s) {
    Int(static_cast<uint32_t>(s.size()));
    Bytes(s.data(), s.size());
  }
  void StringMap(const std::map<std::string, std::string>& m);
  void U16U64Map(const std::map<uint16_t, uint64_t>& m);
  /// Writes opcode + a placeholder length; returns the position to pass to EndRecord.
  size_t BeginRecord(Opcode op);
  /// Patches the record's content length.
  void EndRecord(size_t begin);
  size_t size() const { return out_.size(); }

 private:
  std::vector<uint8_t>& out_;
};

/// Reads fields from a record's content; every overrun throws RecordError naming the file,
/// the offset of the field and which record/field it was.
class ByteReader {
 public:
  ByteReader(const uint8_t* data, size_t size, const std::string& file, uint64_t base_offset,
             const char* record)
      : p_(data), n_(size), file_(file), base_(base_offset), record_(record) {}
  template <class T>
  T Int(const char* field) {
    Need(sizeof(T), field);
    T v;
    std::memcpy(&v, p_ + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::string String(const char* field);
  /// uint32 length-prefixed bytes.
  std::vector<uint8_t> Bytes32(const char* field);
  std::map<std::string, std::string> StringMap(const char* field);
  std::map<uint16_t, uint64_t> U16U64Map(const char* field);
  /// A view of the next `size` bytes.
  const uint8_t* Take(size_t size, const char* field) {
    Need(size, field);
    const uint8_t* p = p_ + pos_;
    pos_ += size;
    return p;
  }
  size_t remaining() const { return n_ - pos_; }
  uint64_t offset() const { return base_ + pos_; }

 private:
  void Need(size_t size, const char* field) const;
  const uint8_t* p_;
  size_t n_;
  size_t pos_ = 0;
  const std::string& file_;
  uint64_t base_;
  const char* record_;
};

/// Record encoders (append one whole record, prefix included).
void AppendSchema(std::vector<uint8_t>& out, const Schema& s);
void AppendChannel(std::vector<uint8_t>& out, const Channel& c);
void AppendMetadata(std::vector<uint8_t>& out, const Metadata& m);
void AppendStatistics(std::vector<uint8_t>& out, const Statistics& s);
void AppendChunkIndex(std::vector<uint8_t>& out, const ChunkIndex& c);

/// Record decoders from a record's content (after the 9-byte prefix); `offset` is the file
/// offset of the content, for errors.
Schema ParseSchema(const uint8_t* p, size_t n, const std::string& file, uint64_t offset);
Channel ParseChannel(const uint8_t* p, size_t n, const std::string& file, uint64_t offset);
Metadata ParseMetadata(const uint8_t* p, size_t n, const std::string& file, uint64_t offset);
Statistics ParseStatistics(const uint8_t* p, size_t n, const std::string& file, uint64_t offset);
ChunkIndex ParseChunkIndex(const uint8_t* p, size_t n, const std::string& file, uint64_t offset);
MessageView ParseMessage(const uint8_t* p, size_t n, const std::string& file, uint64_t offset);

}  // namespace dofc::record::codec
