#include "record/mcap_codec.hpp"

#include <fmt/format.h>

#include <stdexcept>

#include "record/compression.hpp"
#include "record/crc32.hpp"

namespace dofc::record {

std::string_view CompressionName(Compression c) {
  switch (c) {
    case Compression::kZstd:
      return "zstd";
    case Compression::kLz4:
      return "lz4";
    case Compression::kNone:
      break;
  }
  return "";
}

Compression ParseCompression(std::string_view name) {
  if (name.empty() || name == "none") return Compression::kNone;
  if (name == "zstd") return Compression::kZstd;
  if (name == "lz4") return Compression::kLz4;
  throw std::invalid_argument(fmt::format("unknown compression '{}'; use zstd, lz4 or none", name));
}

namespace codec {

void ByteWriter::StringMap(const std::map<std::string, std::string>& m) {
  const size_t at = out_.size();
  Int(uint32_t{0});
  for (const auto& [k, v] : m) {
    String(k);
    String(v);
  }
  const auto len = static_cast<uint32_t>(out_.size() - at - 4);
  std::memcpy(out_.data() + at, &len, 4);
}

void ByteWriter::U16U64Map(const std::map<uint16_t, uint64_t>& m) {
  Int(static_cast<uint32_t>(m.size() * 10));
  for (const auto& [k, v] : m) {
    Int(k);
    Int(v);
  }
}

size_t ByteWriter::BeginRecord(Opcode op) {
  const size_t at = out_.size();
  Int(static_cast<uint8_t>(op));
  Int(uint64_t{0});
  return at;
}

void ByteWriter::EndRecord(size_t begin) {
  const uint64_t len = out_.size() - begin - kRecordPrefixSize;
  std::memcpy(out_.data() + begin + 1, &len, 8);
}

void ByteReader::Need(size_t size, const char* field) const {
  if (size > n_ - pos_) {
    throw RecordError(file_, base_ + pos_,
                      fmt::format("{} record: field '{}' needs {} bytes but only {} are left in "
                                  "the record; the file is corrupt",
                                  record_, field, size, n_ - pos_));
  }
}

std::string ByteReader::String(const char* field) {
  const auto len = Int<uint32_t>(field);
  const uint8_t* p = Take(len, field);
  return std::string(reinterpret_cast<const char*>(p), len);
}

std::vector<uint8_t> ByteReader::Bytes32(const char* field) {
  const auto len = Int<uint32_t>(field);
  const uint8_t* p = Take(len, field);
  return std::vector<uint8_t>(p, p + len);
}

std::map<std::string, std::string> ByteReader::StringMap(const char* field) {
  const auto len = Int<uint32_t>(field);
  ByteReader sub(Take(len, field), len, file_, offset() - len, record_);
  std::map<std::string, std::string> m;
  while (sub.remaining() > 0) {
    std::string k = sub.String(field);
    m[std::move(k)] = sub.String(field);
  }
  return m;
}

std::map<uint16_t, uint64_t> ByteReader::U16U64Map(const char* field) {
  const auto len = Int<uint32_t>(field);
  ByteReader sub(Take(len, field), len, file_, offset() - len, record_);
  std::map<uint16_t, uint64_t> m;
  while (sub.remaining() > 0) {
    const auto k = sub.Int<uint16_t>(field);
    m[k] = sub.Int<uint64_t>(field);
  }
  return m;
}

void AppendSchema(std::vector<uint8_t>& out, const Schema& s) {
  ByteWriter w(out);
  const size_t r = w.BeginRecord(Opcode::kSchema);
  w.Int(s.id);
  w.String(s.name);
  w.String(s.encoding);
  w.Int(static_cast<uint32_t>(s.data.size()));
  w.Bytes(s.data.data(), s.data.size());
  w.EndRecord(r);
}

void AppendChannel(std::vector<uint8_t>& out, const Channel& c) {
  ByteWriter w(out);
  const size_t r = w.BeginRecord(Opcode::kChannel);
  w.Int(c.id);
  w.Int(c.schema_id);
  w.String(c.topic);
  w.String(c.message_encoding);
  w.StringMap(c.metadata);
  w.EndRecord(r);
}

void AppendMetadata(std::vector<uint8_t>& out, const Metadata& m) {
  ByteWriter w(out);
  const size_t r = w.BeginRecord(Opcode::kMetadata);
  w.String(m.name);
  w.StringMap(m.values);
  w.EndRecord(r);
}

void AppendStatistics(std::vector<uint8_t>& out, const Statistics& s) {
  ByteWriter w(out);
  const size_t r = w.BeginRecord(Opcode::kStatistics);
  w.Int(s.message_count);
  w.Int(s.schema_count);
  w.Int(s.channel_count);
  w.Int(s.attachment_count);
  w.Int(s.metadata_count);
  w.Int(s.chunk_count);
  w.Int(s.message_start_time_ns);
  w.Int(s.message_end_time_ns);
  w.U16U64Map(s.channel_message_counts);
  w.EndRecord(r);
}

void AppendChunkIndex(std::vector<uint8_t>& out, const ChunkIndex& c) {
  ByteWriter w(out);
  const size_t r = w.BeginRecord(Opcode::kChunkIndex);
  w.Int(c.message_start_time_ns);
  w.Int(c.message_end_time_ns);
  w.Int(c.chunk_start_offset);
  w.Int(c.chunk_length);
  w.U16U64Map(c.message_index_offsets);
  w.Int(c.message_index_length);
  w.String(CompressionName(c.compression));
  w.Int(c.compressed_size);
  w.Int(c.uncompressed_size);
  w.EndRecord(r);
}

Schema ParseSchema(const uint8_t* p, size_t n, const std::string& file, uint64_t offset) {
  ByteReader r(p, n, file, offset, "Schema");
  Schema s;
  s.id = r.Int<uint16_t>("id");
  s.name = r.String("name");
  s.encoding = r.String("encoding");
  s.data = r.Bytes32("data");
  return s;
}

Channel ParseChannel(const uint8_t* p, size_t n, const std::string& file, uint64_t offset) {
  ByteReader r(p, n, file, offset, "Channel");
  Channel c;
  c.id = r.Int<uint16_t>("id");
  c.schema_id = r.Int<uint16_t>("schema_id");
  c.topic = r.String("topic");
  c.message_encoding = r.String("message_encoding");
  c.metadata = r.StringMap("metadata");
  return c;
}

Metadata ParseMetadata(const uint8_t* p, size_t n, const std::string& file, uint64_t offset) {
  ByteReader r(p, n, file, offset, "Metadata");
  Metadata m;
  m.name = r.String("name");
  m.values = r.StringMap("metadata");
  return m;
}

Statistics ParseStatistics(const uint8_t* p, size_t n, const std::string& file, uint64_t offset) {
  ByteReader r(p, n, file, offset, "Statistics");
  Statistics s;
  s.message_count = r.Int<uint64_t>("message_count");
  s.schema_count = r.Int<uint16_t>("schema_count");
  s.channel_count = r.Int<uint32_t>("channel_count");
  s.attachment_count = r.Int<uint32_t>("attachment_count");
  s.metadata_count = r.Int<uint32_t>("metadata_count");
  s.chunk_count = r.Int<uint32_t>("chunk_count");
  s.message_start_time_ns = r.Int<uint64_t>("message_start_time");
  s.message_end_time_ns = r.Int<uint64_t>("message_end_time");
  s.channel_message_counts = r.U16U64Map("channel_message_counts");
  return s;
}

ChunkIndex ParseChunkIndex(const uint8_t* p, size_t n, const std::string& file, uint64_t offset) {
  ByteReader r(p, n, file, offset, "Chunk Index");
  ChunkIndex c;
  c.message_start_time_ns = r.Int<uint64_t>("message_start_time");
  c.message_end_time_ns = r.Int<uint64_t>("message_end_time");
  c.chunk_start_offset = r.Int<uint64_t>("chunk_start_offset");
  c.chunk_length = r.Int<uint64_t>("chunk_length");
  c.message_index_offsets = r.U16U64Map("message_index_offsets");
  c.message_index_length = r.Int<uint64_t>("message_index_length");
  const uint64_t at = r.offset();
  const std::string comp = r.String("compression");
  try {
    c.compression = ParseCompression(comp);
  } catch (const std::invalid_argument& e) {
    throw RecordError(file, at, e.what());
  }
  c.compressed_size = r.Int<uint64_t>("compressed_size");
  c.uncompressed_size = r.Int<uint64_t>("uncompressed_size");
  return c;
}

std::string OpcodeName(uint8_t op) {
  switch (static_cast<Opcode>(op)) {
    case Opcode::kHeader:
      return "Header";
    case Opcode::kFooter:
      return "Footer";
    case Opcode::kSchema:
      return "Schema";
    case Opcode::kChannel:
      return "Channel";
    case Opcode::kMessage:
      return "Message";
    case Opcode::kChunk:
      return "Chunk";
    case Opcode::kMessageIndex:
      return "Message Index";
    case Opcode::kChunkIndex:
      return "Chunk Index";
    case Opcode::kAttachment:
      return "Attachment";
    case Opcode::kAttachmentIndex:
      return "Attachment Index";
    case Opcode::kStatistics:
      return "Statistics";
    case Opcode::kMetadata:
      return "Metadata";
    case Opcode::kMetadataIndex:
      return "Metadata Index";
    case Opcode::kSummaryOffset:
      return "Summary Offset";
    case Opcode::kDataEnd:
      return "Data End";
  }
  return fmt::format("unknown (opcode 0x{:02x})", op);
}

ChunkHeader ParseChunk(const uint8_t* p, size_t n, const std::string& file, uint64_t offset) {
  ByteReader r(p, n, file, offset, "Chunk");
  ChunkHeader c;
  c.message_start_time_ns = r.Int<uint64_t>("message_start_time");
  c.message_end_time_ns = r.Int<uint64_t>("message_end_time");
  c.uncompressed_size = r.Int<uint64_t>("uncompressed_size");
  c.uncompressed_crc = r.Int<uint32_t>("uncompressed_crc");
  const uint64_t comp_at = r.offset();
  c.compression_name = r.String("compression");
  try {
    c.compression = ParseCompression(c.compression_name);
  } catch (const std::invalid_argument& e) {
    throw RecordError(file, comp_at, fmt::format("chunk compression: {}", e.what()));
  }
  c.records_size = r.Int<uint64_t>("records length");
  if (c.records_size > r.remaining()) {
    throw RecordError(file, r.offset(),
                      fmt::format("Chunk record: records length {} but only {} bytes are left "
                                  "in the record; the chunk is corrupt",
                                  c.records_size, r.remaining()));
  }
  c.records = r.Take(static_cast<size_t>(c.records_size), "records");
  return c;
}

void DecompressChunk(const ChunkHeader& c, uint64_t max_bytes, bool verify_crc,
                     std::vector<uint8_t>& out, const std::string& file, uint64_t chunk_offset) {
  if (c.uncompressed_size > max_bytes) {
    throw RecordError(file, chunk_offset,
                      fmt::format("chunk claims {} uncompressed bytes, more than the reader's "
                                  "limit of {} (ReaderOptions::max_chunk_bytes); the chunk is "
                                  "corrupt or from a writer with huge chunks",
                                  c.uncompressed_size, max_bytes));
  }
  Decompress(c.compression, c.records, static_cast<size_t>(c.records_size), c.uncompressed_size,
             out, file, chunk_offset);
  if (verify_crc && c.uncompressed_crc != 0) {
    const uint32_t got = Crc32(0, out.data(), out.size());
    if (got != c.uncompressed_crc) {
      throw RecordError(file, chunk_offset,
                        fmt::format("chunk CRC mismatch (stored 0x{:08x}, computed 0x{:08x}): the "
                                    "chunk is corrupt; `dofc bag recover {}` keeps the intact "
                                    "chunks",
                                    c.uncompressed_crc, got, file));
    }
  }
}

HeaderRecord ParseHeader(const uint8_t* p, size_t n, const std::string& file, uint64_t offset) {
  ByteReader r(p, n, file, offset, "Header");
  HeaderRecord h;
  h.profile = r.String("profile");
  h.library = r.String("library");
  return h;
}

AttachmentInfo ParseAttachment(const uint8_t* p, size_t n, const std::string& file, uint64_t offset,
                               bool verify_crc) {
  ByteReader r(p, n, file, offset, "Attachment");
  AttachmentInfo a;
  a.log_time_ns = r.Int<uint64_t>("log_time");
  a.create_time_ns = r.Int<uint64_t>("create_time");
  a.name = r.String("name");
  a.media_type = r.String("media_type");
  a.data_size = r.Int<uint64_t>("data length");
  if (a.data_size > r.remaining()) {
    throw RecordError(file, r.offset(),
                      fmt::format("Attachment record: data length {} but only {} bytes are left "
                                  "in the record; the file is corrupt",
                                  a.data_size, r.remaining()));
  }
  r.Take(static_cast<size_t>(a.data_size), "data");
  const size_t covered = n - r.remaining();
  const auto crc = r.Int<uint32_t>("crc");
  if (verify_crc && crc != 0) {
    const uint32_t got = Crc32(0, p, covered);
    if (got != crc) {
      throw RecordError(file, offset,
                        fmt::format("attachment '{}' CRC mismatch (stored 0x{:08x}, computed "
                                    "0x{:08x}): the attachment is corrupt",
                                    a.name, crc, got));
    }
  }
  return a;
}

void AppendAttachment(std::vector<uint8_t>& out, uint64_t log_time_ns, uint64_t create_time_ns,
                      const std::string& name, const std::string& media_type, const uint8_t* data,
                      size_t size, bool crc) {
  ByteWriter w(out);
  const size_t r = w.BeginRecord(Opcode::kAttachment);
  w.Int(log_time_ns);
  w.Int(create_time_ns);
  w.String(name);
  w.String(media_type);
  w.Int(static_cast<uint64_t>(size));
  w.Bytes(data, size);
  const size_t content = r + kRecordPrefixSize;
  w.Int(crc ? Crc32(0, out.data() + content, out.size() - content) : uint32_t{0});
  w.EndRecord(r);
}

IndexEntry ParseMetadataIndex(const uint8_t* p, size_t n, const std::string& file,
                              uint64_t offset) {
  ByteReader r(p, n, file, offset, "Metadata Index");
  IndexEntry e;
  e.offset = r.Int<uint64_t>("offset");
  e.length = r.Int<uint64_t>("length");
  e.name = r.String("name");
  return e;
}

IndexEntry ParseAttachmentIndex(const uint8_t* p, size_t n, const std::string& file,
                                uint64_t offset) {
  ByteReader r(p, n, file, offset, "Attachment Index");
  IndexEntry e;
  e.offset = r.Int<uint64_t>("offset");
  e.length = r.Int<uint64_t>("length");
  e.attachment.offset = e.offset;
  e.attachment.length = e.length;
  e.attachment.log_time_ns = r.Int<uint64_t>("log_time");
  e.attachment.create_time_ns = r.Int<uint64_t>("create_time");
  e.attachment.data_size = r.Int<uint64_t>("data_size");
  e.attachment.name = r.String("name");
  e.attachment.media_type = r.String("media_type");
  e.name = e.attachment.name;
  return e;
}

MessageView ParseMessage(const uint8_t* p, size_t n, const std::string& file, uint64_t offset) {
  ByteReader r(p, n, file, offset, "Message");
  MessageView m;
  m.channel_id = r.Int<uint16_t>("channel_id");
  m.sequence = r.Int<uint32_t>("sequence");
  m.log_time_ns = r.Int<uint64_t>("log_time");
  m.publish_time_ns = r.Int<uint64_t>("publish_time");
  m.size = r.remaining();
  m.data = r.Take(m.size, "data");
  return m;
}

}  // namespace codec
}  // namespace dofc::record
