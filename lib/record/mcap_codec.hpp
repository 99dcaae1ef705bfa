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

/// Little-endian uint64 at `p` (no bounds check: the caller has checked 8 bytes).
inline uint64_t U64At(const uint8_t* p) {
  uint64_t v;
  std::memcpy(&v, p, 8);
  return v;
}

/// "Schema", "Chunk", … for an opcode; "unknown (0xNN)" for one the spec does not define.
std::string OpcodeName(uint8_t op);
/// True for the opcodes the spec defines (0x01 … 0x0F).
inline bool IsKnownOpcode(uint8_t op) { return op >= 0x01 && op <= 0x0F; }

/// A Chunk record's fields; `records` points into the content passed to ParseChunk.
struct ChunkHeader {
  uint64_t message_start_time_ns = 0;
  uint64_t message_end_time_ns = 0;
  uint64_t uncompressed_size = 0;
  uint32_t uncompressed_crc = 0;
  std::string compression_name;
  Compression compression = Compression::kNone;
  const uint8_t* records = nullptr;
  uint64_t records_size = 0;
};
/// @throws RecordError (file, offset) for a field past the record or an unknown compression.
ChunkHeader ParseChunk(const uint8_t* p, size_t n, const std::string& file, uint64_t offset);
/// Decompresses a chunk's records into `out` and checks its CRC (when `verify_crc` and the
/// stored CRC is not 0). `chunk_offset` is the chunk's opcode offset, for errors.
/// @throws RecordError naming the offset when `uncompressed_size` exceeds `max_bytes`, the data
/// does not decompress to it, or the CRC differs.
void DecompressChunk(const ChunkHeader& chunk, uint64_t max_bytes, bool verify_crc,
                     std::vector<uint8_t>& out, const std::string& file, uint64_t chunk_offset);

/// Calls `f(op, content, content_size, position)` for each record of a chunk's decompressed
/// records (position: of the opcode within `records`). @throws RecordError (at `chunk_offset`)
/// for a partial prefix or a length past the end.
template <class F>
void ForEachChunkRecord(const std::vector<uint8_t>& records, const std::string& file,
                        uint64_t chunk_offset, F&& f) {
  size_t pos = 0;
  while (pos < records.size()) {
    if (records.size() - pos < kRecordPrefixSize) {
      throw RecordError(file, chunk_offset,
                        "chunk: partial record prefix at chunk offset " + std::to_string(pos) +
                            "; the chunk is corrupt");
    }
    const uint8_t op = records[pos];
    const uint64_t len = U64At(records.data() + pos + 1);
    if (len > records.size() - pos - kRecordPrefixSize) {
      throw RecordError(file, chunk_offset,
                        "chunk: " + OpcodeName(op) + " record at chunk offset " +
                            std::to_string(pos) + " claims " + std::to_string(len) +
                            " bytes, past the chunk's " + std::to_string(records.size()));
    }
    f(op, records.data() + pos + kRecordPrefixSize, static_cast<size_t>(len), pos);
    pos += kRecordPrefixSize + static_cast<size_t>(len);
  }
}

/// Header record: profile and library.
struct HeaderRecord {
  std::string profile;
  std::string library;
};
HeaderRecord ParseHeader(const uint8_t* p, size_t n, const std::string& file, uint64_t offset);

/// An Attachment record's listing (offset/length of the record filled by the caller); checks
/// the record's CRC when `verify_crc` and it is not 0. @throws RecordError.
AttachmentInfo ParseAttachment(const uint8_t* p, size_t n, const std::string& file, uint64_t offset,
                               bool verify_crc);
/// Appends an Attachment record (CRC computed when `crc`).
void AppendAttachment(std::vector<uint8_t>& out, uint64_t log_time_ns, uint64_t create_time_ns,
                      const std::string& name, const std::string& media_type, const uint8_t* data,
                      size_t size, bool crc);

/// Metadata Index / Attachment Index: where the record is (whole record, prefix included).
struct IndexEntry {
  uint64_t offset = 0;
  uint64_t length = 0;
  std::string name;
  AttachmentInfo attachment;  ///< Attachment Index only
};
IndexEntry ParseMetadataIndex(const uint8_t* p, size_t n, const std::string& file, uint64_t offset);
IndexEntry ParseAttachmentIndex(const uint8_t* p, size_t n, const std::string& file,
                                uint64_t offset);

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
