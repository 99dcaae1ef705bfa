#include "record/mcap_reader.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstring>

#include "record/compression.hpp"
#include "record/crc32.hpp"
#include "record/mcap_codec.hpp"
#include "record/record_error.hpp"

namespace dofc::record {
namespace {

using codec::ByteReader;

std::string Hex(uint32_t v) { return fmt::format("0x{:08x}", v); }

uint64_t U64At(const std::vector<uint8_t>& b, size_t at) {
  uint64_t v;
  std::memcpy(&v, b.data() + at, 8);
  return v;
}

const char* OpName(uint8_t op) {
  switch (static_cast<Opcode>(op)) {
    case Opcode::kHeader: return "Header";
    case Opcode::kFooter: return "Footer";
    case Opcode::kSchema: return "Schema";
    case Opcode::kChannel: return "Channel";
    case Opcode::kMessage: return "Message";
    case Opcode::kChunk: return "Chunk";
    case Opcode::kMessageIndex: return "Message Index";
    case Opcode::kChunkIndex: return "Chunk Index";
    case Opcode::kAttachment: return "Attachment";
    case Opcode::kAttachmentIndex: return "Attachment Index";
    case Opcode::kStatistics: return "Statistics";
    case Opcode::kMetadata: return "Metadata";
    case Opcode::kMetadataIndex: return "Metadata Index";
    case Opcode::kSummaryOffset: return "Summary Offset";
    case Opcode::kDataEnd: return "Data End";
  }
  return "unknown";
}

}  // namespace

McapReader::McapReader(const Source& source, ReaderOptions options)
    : source_(source), options_(options) {
  info_.file_size = source_.Size();
  const std::string& file = source_.name();
  std::vector<uint8_t> magic;
  if (info_.file_size < kMagicSize) {
    throw RecordError(file, 0,
                      fmt::format("not an MCAP file: {} bytes, shorter than the 8-byte magic",
                                  info_.file_size));
  }
  source_.Read(0, kMagicSize, magic);
  if (std::memcmp(magic.data(), kMagic, kMagicSize) != 0) {
    throw RecordError(file, 0,
                      "not an MCAP file: the first 8 bytes are not the MCAP magic "
                      "(0x89 'MCAP0' CR LF); give a .mcap file written by `dofc record`");
  }
  if (options_.use_summary && ReadSummary()) return;
  Scan(info_, nullptr);
}

bool McapReader::ReadSummary() {
  const std::string& file = source_.name();
  const uint64_t size = info_.file_size;
  const uint64_t footer_at = size >= kMagicSize + kRecordPrefixSize + kFooterContentSize
                                 ? size - kMagicSize - kRecordPrefixSize - kFooterContentSize
                                 : 0;
  if (footer_at < kMagicSize + kRecordPrefixSize) return false;
  std::vector<uint8_t> tail;
  source_.Read(footer_at, size - footer_at, tail);
  if (std::memcmp(tail.data() + kRecordPrefixSize + kFooterContentSize, kMagic, kMagicSize) != 0 ||
      tail[0] != static_cast<uint8_t>(Opcode::kFooter) || U64At(tail, 1) != kFooterContentSize) {
    return false;  // no footer: a truncated file, scanned instead
  }
  Footer f;
  f.summary_start = U64At(tail, 9);
  f.summary_offset_start = U64At(tail, 17);
  std::memcpy(&f.summary_crc, tail.data() + 25, 4);
  if (f.summary_start == 0) return false;  // complete but without a summary
  if (f.summary_start < kMagicSize || f.summary_start > footer_at) {
    throw RecordError(file, footer_at + 9,
                      fmt::format("footer: summary_start {} is outside the file (footer at {})",
                                  f.summary_start, footer_at));
  }
  std::vector<uint8_t> summary;
  source_.Read(f.summary_start, footer_at - f.summary_start, summary);
  if (options_.verify_crcs && f.summary_crc != 0) {
    uint32_t crc = Crc32(0, summary.data(), summary.size());
    crc = Crc32(crc, tail.data(), kRecordPrefixSize + 16);
    if (crc != f.summary_crc) {
      throw RecordError(file, f.summary_start,
                        fmt::format("summary CRC mismatch (footer says {}, computed {}): the "
                                    "summary is corrupt; `dofc bag recover {}` rebuilds it",
                                    Hex(f.summary_crc), Hex(crc), file));
    }
  }
  size_t pos = 0;
  std::vector<uint8_t> meta;
  while (pos < summary.size()) {
    const uint64_t at = f.summary_start + pos;
    if (summary.size() - pos < kRecordPrefixSize) {
      throw RecordError(file, at, "summary: partial record prefix; the summary is corrupt");
    }
    const uint8_t op = summary[pos];
    const uint64_t len = U64At(summary, pos + 1);
    if (len > summary.size() - pos - kRecordPrefixSize) {
      throw RecordError(file, at,
                        fmt::format("summary: {} record claims {} bytes, past the footer",
                                    OpName(op), len));
    }
    const uint8_t* c = summary.data() + pos + kRecordPrefixSize;
    const auto n = static_cast<size_t>(len);
    const uint64_t content_at = at + kRecordPrefixSize;
    switch (static_cast<Opcode>(op)) {
      case Opcode::kSchema: {
        Schema s = codec::ParseSchema(c, n, file, content_at);
        info_.schemas[s.id] = std::move(s);
        break;
      }
      case Opcode::kChannel: {
        Channel ch = codec::ParseChannel(c, n, file, content_at);
        info_.channels[ch.id] = std::move(ch);
        break;
      }
      case Opcode::kStatistics:
        info_.statistics = codec::ParseStatistics(c, n, file, content_at);
        break;
      case Opcode::kChunkIndex:
        info_.chunk_indexes.push_back(codec::ParseChunkIndex(c, n, file, content_at));
        break;
      case Opcode::kMetadataIndex: {
        ByteReader r(c, n, file, content_at, "Metadata Index");
        const auto off = r.Int<uint64_t>("offset");
        const auto length = r.Int<uint64_t>("length");
        if (off + length > f.summary_start || length < kRecordPrefixSize) {
          throw RecordError(file, content_at, "Metadata Index points outside the data section");
        }
        source_.Read(off, static_cast<size_t>(length), meta);
        info_.metadata.push_back(codec::ParseMetadata(meta.data() + kRecordPrefixSize,
                                                      meta.size() - kRecordPrefixSize, file,
                                                      off + kRecordPrefixSize));
        break;
      }
      default:
        break;  // Summary Offsets, attachment indexes, future records
    }
    pos += kRecordPrefixSize + n;
  }
  // The header, for profile/library.
  std::vector<uint8_t> head;
  source_.Read(kMagicSize, kRecordPrefixSize, head);
  if (head[0] == static_cast<uint8_t>(Opcode::kHeader)) {
    const uint64_t len = U64At(head, 1);
    if (len <= f.summary_start) {
      source_.Read(kMagicSize + kRecordPrefixSize, static_cast<size_t>(len), head);
      ByteReader r(head.data(), head.size(), file, kMagicSize + kRecordPrefixSize, "Header");
      info_.profile = r.String("profile");
      info_.library = r.String("library");
    }
  }
  for (const auto& ci : info_.chunk_indexes) {
    if (ci.chunk_start_offset + ci.chunk_length > f.summary_start) {
      throw RecordError(file, ci.chunk_start_offset,
                        fmt::format("chunk index: chunk of {} bytes runs past the data section "
                                    "(summary at {}); `dofc bag recover {}` rebuilds the index",
                                    ci.chunk_length, f.summary_start, file));
    }
  }
  std::sort(info_.chunk_indexes.begin(), info_.chunk_indexes.end(),
            [](const ChunkIndex& a, const ChunkIndex& b) {
              return a.chunk_start_offset < b.chunk_start_offset;
            });
  info_.from_summary = true;
  info_.valid_end_offset = f.summary_start;
  return true;
}

void McapReader::HandleMessage(const MessageView& m, uint64_t offset,
                               const MessageCallback* callback, RecordingInfo& info) const {
  const auto it = info.channels.find(m.channel_id);
  if (it == info.channels.end()) {
    throw RecordError(source_.name(), offset,
                      fmt::format("message on channel {} before any Channel record with that id",
                                  m.channel_id));
  }
  if (callback != nullptr) (*callback)(m, it->second);
  Statistics& s = info.statistics;
  if (s.message_count == 0) s.message_start_time_ns = s.message_end_time_ns = m.log_time_ns;
  s.message_start_time_ns = std::min(s.message_start_time_ns, m.log_time_ns);
  s.message_end_time_ns = std::max(s.message_end_time_ns, m.log_time_ns);
  ++s.message_count;
  ++s.channel_message_counts[m.channel_id];
}

bool McapReader::ReadChunk(uint64_t offset, const uint8_t* content, size_t size,
                           const MessageCallback* callback, RecordingInfo& info) const {
  const std::string& file = source_.name();
  const uint64_t content_at = offset + kRecordPrefixSize;
  ByteReader r(content, size, file, content_at, "Chunk");
  ChunkIndex ci;
  ci.chunk_start_offset = offset;
  ci.chunk_length = kRecordPrefixSize + size;
  ci.message_start_time_ns = r.Int<uint64_t>("message_start_time");
  ci.message_end_time_ns = r.Int<uint64_t>("message_end_time");
  ci.uncompressed_size = r.Int<uint64_t>("uncompressed_size");
  const auto crc = r.Int<uint32_t>("uncompressed_crc");
  const uint64_t comp_at = r.offset();
  const std::string comp = r.String("compression");
  const auto records_size = r.Int<uint64_t>("records length");
  const uint8_t* records = r.Take(static_cast<size_t>(records_size), "records");
  ci.compressed_size = records_size;
  std::vector<uint8_t> plain;
  try {
    try {
      ci.compression = ParseCompression(comp);
    } catch (const std::invalid_argument& e) {
      throw RecordError(file, comp_at, e.what());
    }
    if (ci.uncompressed_size > (uint64_t{1} << 34)) {
      throw RecordError(file, offset,
                        fmt::format("chunk claims {} uncompressed bytes; the chunk is corrupt",
                                    ci.uncompressed_size));
    }
    Decompress(ci.compression, records, static_cast<size_t>(records_size), ci.uncompressed_size,
               plain, file, offset);
    if (options_.verify_crcs && crc != 0) {
      const uint32_t got = Crc32(0, plain.data(), plain.size());
      if (got != crc) {
        throw RecordError(file, offset,
                          fmt::format("chunk CRC mismatch (stored {}, computed {}): the chunk is "
                                      "corrupt; `dofc bag recover {}` keeps the intact chunks",
                                      Hex(crc), Hex(got), file));
      }
    }
  } catch (const RecordError& e) {
    if (!options_.skip_bad_chunks) throw;
    info.bad_chunks.push_back({offset, e.what()});
    return false;
  }
  size_t pos = 0;
  while (pos < plain.size()) {
    if (plain.size() - pos < kRecordPrefixSize) {
      throw RecordError(file, offset,
                        fmt::format("chunk: partial record at chunk offset {}", pos));
    }
    const uint8_t op = plain[pos];
    const uint64_t len = U64At(plain, pos + 1);
    if (len > plain.size() - pos - kRecordPrefixSize) {
      throw RecordError(file, offset,
                        fmt::format("chunk: {} record at chunk offset {} claims {} bytes, past "
                                    "the chunk's {}",
                                    OpName(op), pos, len, plain.size()));
    }
    const uint8_t* c = plain.data() + pos + kRecordPrefixSize;
    const auto n = static_cast<size_t>(len);
    switch (static_cast<Opcode>(op)) {
      case Opcode::kSchema: {
        Schema s = codec::ParseSchema(c, n, file, offset);
        info.schemas[s.id] = std::move(s);
        break;
      }
      case Opcode::kChannel: {
        Channel ch = codec::ParseChannel(c, n, file, offset);
        info.channels[ch.id] = std::move(ch);
        break;
      }
      case Opcode::kMessage:
        HandleMessage(codec::ParseMessage(c, n, file, offset), offset, callback, info);
        break;
      default:
        break;
    }
    pos += kRecordPrefixSize + n;
  }
  info.chunk_indexes.push_back(std::move(ci));
  ++info.statistics.chunk_count;
  return true;
}

void McapReader::Scan(RecordingInfo& info, const MessageCallback* callback) const {
  const std::string& file = source_.name();
  const uint64_t size = source_.Size();
  info.file_size = size;
  uint64_t pos = kMagicSize;
  uint32_t crc = Crc32(0, kMagic, kMagicSize);
  std::vector<uint8_t> prefix;
  std::vector<uint8_t> content;
  bool ended = false;
  while (!ended) {
    if (pos == size) {
      info.truncation = "the file ends without a Data End record (the recorder did not close it)";
      break;
    }
    if (size - pos < kRecordPrefixSize) {
      info.truncation = fmt::format("partial record prefix at offset {} ({} bytes left)", pos,
                                    size - pos);
      break;
    }
    source_.Read(pos, kRecordPrefixSize, prefix);
    const uint8_t op = prefix[0];
    const uint64_t len = U64At(prefix, 1);
    if (len > size - pos - kRecordPrefixSize) {
      info.truncation = fmt::format("{} record at offset {} claims {} bytes but the file ends "
                                    "{} bytes later",
                                    OpName(op), pos, len, size - pos - kRecordPrefixSize);
      break;
    }
    if (pos == kMagicSize && op != static_cast<uint8_t>(Opcode::kHeader)) {
      throw RecordError(file, pos, fmt::format("the first record is {} (opcode 0x{:02x}), not "
                                               "a Header; the file is corrupt",
                                               OpName(op), op));
    }
    source_.Read(pos + kRecordPrefixSize, static_cast<size_t>(len), content);
    const uint64_t content_at = pos + kRecordPrefixSize;
    const uint8_t* c = content.data();
    const auto n = content.size();
    switch (static_cast<Opcode>(op)) {
      case Opcode::kHeader: {
        ByteReader r(c, n, file, content_at, "Header");
        info.profile = r.String("profile");
        info.library = r.String("library");
        break;
      }
      case Opcode::kSchema: {
        Schema s = codec::ParseSchema(c, n, file, content_at);
        info.schemas[s.id] = std::move(s);
        ++info.statistics.schema_count;
        break;
      }
      case Opcode::kChannel: {
        Channel ch = codec::ParseChannel(c, n, file, content_at);
        info.channels[ch.id] = std::move(ch);
        ++info.statistics.channel_count;
        break;
      }
      case Opcode::kMessage:
        HandleMessage(codec::ParseMessage(c, n, file, content_at), content_at, callback, info);
        break;
      case Opcode::kChunk:
        ReadChunk(pos, c, n, callback, info);
        break;
      case Opcode::kMetadata:
        info.metadata.push_back(codec::ParseMetadata(c, n, file, content_at));
        ++info.statistics.metadata_count;
        break;
      case Opcode::kDataEnd: {
        ByteReader r(c, n, file, content_at, "Data End");
        const auto stored = r.Int<uint32_t>("data_section_crc");
        // With skipped bad chunks the mismatch is already explained by them.
        if (options_.verify_crcs && stored != 0 && stored != crc && info.bad_chunks.empty()) {
          throw RecordError(file, pos,
                            fmt::format("data section CRC mismatch (Data End says {}, computed "
                                        "{}): some record before it is corrupt",
                                        Hex(stored), Hex(crc)));
        }
        ended = true;
        break;
      }
      case Opcode::kFooter:
        ended = true;
        break;
      default:
        break;  // message indexes, attachments, unknown future records
    }
    if (options_.verify_crcs) {
      crc = Crc32(crc, prefix.data(), prefix.size());
      crc = Crc32(crc, content.data(), content.size());
    }
    pos += kRecordPrefixSize + len;
    info.valid_end_offset = pos;
  }
  info.truncated = !ended;
  info.statistics.channel_count = static_cast<uint32_t>(info.channels.size());
  info.statistics.schema_count = static_cast<uint16_t>(info.schemas.size());
}

void McapReader::ReadMessages(const MessageCallback& callback) const {
  if (!info_.from_summary) {
    RecordingInfo scratch;
    Scan(scratch, &callback);
    return;
  }
  RecordingInfo scratch;
  scratch.channels = info_.channels;
  scratch.schemas = info_.schemas;
  std::vector<uint8_t> chunk;
  for (const auto& ci : info_.chunk_indexes) {
    source_.Read(ci.chunk_start_offset, static_cast<size_t>(ci.chunk_length), chunk);
    if (chunk[0] != static_cast<uint8_t>(Opcode::kChunk) ||
        U64At(chunk, 1) != ci.chunk_length - kRecordPrefixSize) {
      throw RecordError(source_.name(), ci.chunk_start_offset,
                        "the chunk index points at no chunk of that length; the summary is "
                        "stale or corrupt: `dofc bag recover` rebuilds it");
    }
    ReadChunk(ci.chunk_start_offset, chunk.data() + kRecordPrefixSize,
              chunk.size() - kRecordPrefixSize, &callback, scratch);
  }
}

}  // namespace dofc::record
