#include "record/mcap_reader.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstring>

#include "record/crc32.hpp"
#include "record/mcap_codec.hpp"
#include "record/record_error.hpp"
#include "record/record_scanner.hpp"

namespace dofc::record {
namespace {

using codec::ByteReader;
using codec::OpcodeName;
using codec::U64At;

std::string Hex(uint32_t v) { return fmt::format("0x{:08x}", v); }

std::string TooLarge(uint8_t op, uint64_t length, uint64_t limit) {
  return fmt::format(
      "{} record claims {} bytes, more than the reader's limit of {} "
      "(ReaderOptions::max_record_bytes); the file is corrupt",
      OpcodeName(op), length, limit);
}

// Adds one message to the statistics a scan builds.
void Count(const MessageView& m, Statistics& s) {
  if (s.message_count == 0) s.message_start_time_ns = s.message_end_time_ns = m.log_time_ns;
  s.message_start_time_ns = std::min(s.message_start_time_ns, m.log_time_ns);
  s.message_end_time_ns = std::max(s.message_end_time_ns, m.log_time_ns);
  ++s.message_count;
  ++s.channel_message_counts[m.channel_id];
}

}  // namespace

McapReader::McapReader(const Source& source, ReaderOptions options)
    : source_(source), options_(options) {
  info_.file_size = source_.Size();
  data_end_ = info_.file_size;
  const std::string& file = source_.name();
  std::vector<uint8_t> magic;
  if (info_.file_size < kMagicSize) {
    throw RecordError(
        file, 0,
        fmt::format("not an MCAP file: {} bytes, shorter than the 8-byte magic", info_.file_size));
  }
  source_.Read(0, kMagicSize, magic);
  if (std::memcmp(magic.data(), kMagic, kMagicSize) != 0) {
    throw RecordError(file, 0,
                      "not an MCAP file: the first 8 bytes are not the MCAP magic "
                      "(0x89 'MCAP0' CR LF); give a .mcap file");
  }
  if (options_.use_summary && ReadSummary()) return;
  // The summary (if any) lacks something: everything from the data section, completed by
  // what only the summary has (a channel never used, say).
  const RecordingInfo summary = info_;
  info_ = RecordingInfo{};
  info_.file_size = summary.file_size;
  info_.has_summary = summary.has_summary;
  info_.summary_gaps = summary.summary_gaps;
  Scan(info_, nullptr, options_.verify_crcs);
  for (const auto& [id, s] : summary.schemas) info_.schemas.emplace(id, s);
  for (const auto& [id, c] : summary.channels) info_.channels.emplace(id, c);
  info_.statistics.schema_count = static_cast<uint16_t>(info_.schemas.size());
  info_.statistics.channel_count = static_cast<uint32_t>(info_.channels.size());
}

bool McapReader::ReadSummary() {
  const std::string& file = source_.name();
  const uint64_t size = info_.file_size;
  constexpr uint64_t kFooterRecord = kRecordPrefixSize + kFooterContentSize;
  if (size < 2 * kMagicSize + kRecordPrefixSize + kFooterRecord) return false;
  const uint64_t footer_at = size - kMagicSize - kFooterRecord;
  std::vector<uint8_t> tail;
  source_.Read(footer_at, static_cast<size_t>(size - footer_at), tail);
  if (std::memcmp(tail.data() + kFooterRecord, kMagic, kMagicSize) != 0 ||
      tail[0] != static_cast<uint8_t>(Opcode::kFooter) ||
      U64At(tail.data() + 1) != kFooterContentSize) {
    return false;  // no footer where an unpadded one is: truncated, or padded; scanned instead
  }
  Footer f;
  f.summary_start = U64At(tail.data() + 9);
  f.summary_offset_start = U64At(tail.data() + 17);
  std::memcpy(&f.summary_crc, tail.data() + 25, 4);
  data_end_ = footer_at;
  if (f.summary_start == 0) return false;  // complete but without a summary
  if (f.summary_start < kMagicSize || f.summary_start > footer_at) {
    throw RecordError(file, footer_at + kRecordPrefixSize,
                      fmt::format("footer: summary_start {} is outside the file (footer at {}); "
                                  "`dofc bag recover {}` rebuilds the summary",
                                  f.summary_start, footer_at, file));
  }
  if (footer_at - f.summary_start > options_.max_record_bytes) {
    throw RecordError(file, f.summary_start,
                      fmt::format("summary section of {} bytes, more than the reader's limit of "
                                  "{} (ReaderOptions::max_record_bytes)",
                                  footer_at - f.summary_start, options_.max_record_bytes));
  }
  info_.has_summary = true;
  data_end_ = f.summary_start;
  std::vector<uint8_t> summary;
  source_.Read(f.summary_start, static_cast<size_t>(footer_at - f.summary_start), summary);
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
  bool have_statistics = false;
  std::vector<codec::IndexEntry> metadata_indexes;
  std::vector<codec::IndexEntry> attachment_indexes;
  size_t pos = 0;
  while (pos < summary.size()) {
    const uint64_t at = f.summary_start + pos;
    if (summary.size() - pos < kRecordPrefixSize) {
      throw RecordError(file, at, "summary: partial record prefix; the summary is corrupt");
    }
    const uint8_t op = summary[pos];
    const uint64_t len = U64At(summary.data() + pos + 1);
    if (len > summary.size() - pos - kRecordPrefixSize) {
      throw RecordError(
          file, at,
          fmt::format("summary: {} record claims {} bytes, past the footer", OpcodeName(op), len));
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
        have_statistics = true;
        break;
      case Opcode::kChunkIndex:
        info_.chunk_indexes.push_back(codec::ParseChunkIndex(c, n, file, content_at));
        break;
      case Opcode::kMetadataIndex:
        metadata_indexes.push_back(codec::ParseMetadataIndex(c, n, file, content_at));
        break;
      case Opcode::kAttachmentIndex:
        attachment_indexes.push_back(codec::ParseAttachmentIndex(c, n, file, content_at));
        break;
      default:
        break;  // Summary Offsets, future records
    }
    pos += kRecordPrefixSize + n;
  }
  // Is the summary enough? The spec makes every summary record optional.
  std::vector<std::string> gaps;
  const Statistics& st = info_.statistics;
  if (!have_statistics) {
    gaps.push_back("no Statistics record");
  } else {
    if (info_.channels.size() < st.channel_count) {
      gaps.push_back(
          fmt::format("{} of {} Channel records", info_.channels.size(), st.channel_count));
    }
    if (info_.schemas.size() < st.schema_count) {
      gaps.push_back(fmt::format("{} of {} Schema records", info_.schemas.size(), st.schema_count));
    }
    uint64_t sum = 0;
    for (const auto& [id, n] : st.channel_message_counts) {
      sum += n;
      if (!info_.channels.count(id)) gaps.push_back(fmt::format("no Channel record {}", id));
    }
    if (sum != st.message_count) {
      gaps.push_back(fmt::format("per-channel counts add up to {}, not {}", sum, st.message_count));
    }
    for (const auto& [id, c] : info_.channels) {
      if (c.schema_id != 0 && !info_.schemas.count(c.schema_id)) {
        gaps.push_back(fmt::format("no Schema record {}", c.schema_id));
      }
    }
    if (metadata_indexes.size() < st.metadata_count) {
      gaps.push_back(fmt::format("{} of {} Metadata Index records", metadata_indexes.size(),
                                 st.metadata_count));
    }
    if (attachment_indexes.size() < st.attachment_count) {
      gaps.push_back(fmt::format("{} of {} Attachment Index records", attachment_indexes.size(),
                                 st.attachment_count));
    }
  }
  if (!gaps.empty()) {
    info_.summary_gaps = fmt::format("{}", fmt::join(gaps, "; "));
    return false;
  }
  RecordScanner scanner(source_, options_.max_record_bytes);
  // Metadata through its indexes. An index that points at no Metadata record of its length (a
  // stale summary, or a writer's bug: @mcap/core 2.2.2 writes wrong offsets for unchunked files)
  // makes the summary insufficient: the data section has the records.
  for (const auto& e : metadata_indexes) {
    uint8_t op = 0;
    uint64_t len = 0;
    if (e.length < kRecordPrefixSize || e.offset < kMagicSize ||
        scanner.ReadPrefix(e.offset, f.summary_start, op, len) != RecordScanner::Prefix::kOk ||
        op != static_cast<uint8_t>(Opcode::kMetadata) || len + kRecordPrefixSize > e.length) {
      info_.summary_gaps = fmt::format(
          "the Metadata Index '{}' points at no Metadata record of "
          "{} bytes at offset {}",
          e.name, e.length, e.offset);
      info_.metadata.clear();
      return false;
    }
    const uint8_t* c = scanner.Bytes(e.offset + kRecordPrefixSize, static_cast<size_t>(len));
    info_.metadata.push_back(
        codec::ParseMetadata(c, static_cast<size_t>(len), file, e.offset + kRecordPrefixSize));
  }
  for (const auto& e : attachment_indexes) info_.attachments.push_back(e.attachment);
  uint8_t op = 0;
  uint64_t len = 0;
  if (scanner.ReadPrefix(kMagicSize, f.summary_start, op, len) == RecordScanner::Prefix::kOk &&
      op == static_cast<uint8_t>(Opcode::kHeader)) {
    const codec::HeaderRecord h =
        codec::ParseHeader(scanner.Bytes(kMagicSize + kRecordPrefixSize, len), len, file,
                           kMagicSize + kRecordPrefixSize);
    info_.profile = h.profile;
    info_.library = h.library;
  }
  for (const auto& ci : info_.chunk_indexes) {
    if (ci.chunk_start_offset > f.summary_start ||
        ci.chunk_length > f.summary_start - ci.chunk_start_offset) {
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

void McapReader::Scan(RecordingInfo& info, const MessageCallback* callback,
                      bool check_data_crc) const {
  const std::string& file = source_.name();
  RecordScanner scanner(source_, options_.max_record_bytes);
  uint64_t pos = kMagicSize;
  uint32_t crc = Crc32(0, kMagic, kMagicSize);
  std::vector<uint8_t> plain;
  bool ended = false;
  auto channel_of = [&](const MessageView& m, uint64_t at) -> const Channel& {
    const auto it = info.channels.find(m.channel_id);
    if (it != info.channels.end()) return it->second;
    const auto known = info_.channels.find(m.channel_id);  // one the summary defines
    if (&info != &info_ && known != info_.channels.end()) return known->second;
    throw RecordError(file, at,
                      fmt::format("message on channel {} but no Channel record with that id "
                                  "precedes it; the file is corrupt",
                                  m.channel_id));
  };
  auto on_message = [&](const MessageView& m, uint64_t at) {
    const Channel& c = channel_of(m, at);
    if (callback != nullptr) (*callback)(m, c);
    Count(m, info.statistics);
  };
  // A chunk's records, parsed and checked before any message of it is handed out.
  struct Inner {
    uint8_t op;
    const uint8_t* content;
    size_t size;
    MessageView message;
  };
  std::vector<Inner> inner;
  auto chunk = [&](uint64_t at, const uint8_t* c, size_t n) {
    const uint64_t content_at = at + kRecordPrefixSize;
    inner.clear();
    try {
      const codec::ChunkHeader h = codec::ParseChunk(c, n, file, content_at);
      codec::DecompressChunk(h, options_.max_chunk_bytes, options_.verify_crcs, plain, file, at);
      codec::ForEachChunkRecord(
          plain, file, at, [&](uint8_t op, const uint8_t* r, size_t len, size_t) {
            Inner i{op, r, len, {}};
            if (op == static_cast<uint8_t>(Opcode::kMessage)) {
              i.message = codec::ParseMessage(r, len, file, at);
            } else if (op == static_cast<uint8_t>(Opcode::kSchema)) {
              codec::ParseSchema(r, len, file, at);
            } else if (op == static_cast<uint8_t>(Opcode::kChannel)) {
              codec::ParseChannel(r, len, file, at);
            } else {
              return;  // the spec allows only the three above in a chunk; others are ignored
            }
            inner.push_back(i);
          });
      ChunkIndex ci;
      ci.chunk_start_offset = at;
      ci.chunk_length = kRecordPrefixSize + n;
      ci.message_start_time_ns = h.message_start_time_ns;
      ci.message_end_time_ns = h.message_end_time_ns;
      ci.compression = h.compression;
      ci.compressed_size = h.records_size;
      ci.uncompressed_size = h.uncompressed_size;
      info.chunk_indexes.push_back(std::move(ci));
    } catch (const RecordError& e) {
      if (!options_.skip_bad_chunks) throw;
      info.bad_chunks.push_back({at, e.what()});
      return;
    }
    ++info.statistics.chunk_count;
    for (const Inner& i : inner) {
      if (i.op == static_cast<uint8_t>(Opcode::kMessage)) {
        on_message(i.message, at);
      } else if (i.op == static_cast<uint8_t>(Opcode::kSchema)) {
        Schema s = codec::ParseSchema(i.content, i.size, file, at);
        info.schemas[s.id] = std::move(s);
      } else {
        Channel ch = codec::ParseChannel(i.content, i.size, file, at);
        info.channels[ch.id] = std::move(ch);
      }
    }
  };
  while (!ended) {
    uint8_t op = 0;
    uint64_t len = 0;
    const RecordScanner::Prefix prefix = scanner.ReadPrefix(pos, data_end_, op, len);
    if (prefix == RecordScanner::Prefix::kEnd) {
      // A summary or footer follows: the data section simply has no Data End record.
      ended = data_end_ < info.file_size;
      if (!ended) {
        info.truncation = "the file ends without a Data End record (the writer did not close it)";
      }
      break;
    }
    if (prefix == RecordScanner::Prefix::kPartial) {
      info.truncation =
          fmt::format("partial record prefix at offset {} ({} bytes left)", pos, data_end_ - pos);
      break;
    }
    if (prefix == RecordScanner::Prefix::kPastEnd) {
      info.truncation = fmt::format(
          "{} record at offset {} claims {} bytes but the file ends "
          "{} bytes later",
          OpcodeName(op), pos, len, data_end_ - pos - kRecordPrefixSize);
      break;
    }
    if (prefix == RecordScanner::Prefix::kTooLarge) {
      throw RecordError(file, pos, TooLarge(op, len, options_.max_record_bytes));
    }
    if (pos == kMagicSize && op != static_cast<uint8_t>(Opcode::kHeader)) {
      throw RecordError(file, pos,
                        fmt::format("the first record is {}, not a Header; the file "
                                    "is corrupt: `dofc bag recover {}` salvages it",
                                    OpcodeName(op), file));
    }
    const uint64_t content_at = pos + kRecordPrefixSize;
    const auto n = static_cast<size_t>(len);
    const uint8_t* c = scanner.Bytes(content_at, n);
    uint32_t crc_after = crc;  // Data End's CRC covers everything before Data End itself
    if (check_data_crc) {
      crc_after = Crc32(crc, scanner.Bytes(pos, kRecordPrefixSize), kRecordPrefixSize);
      c = scanner.Bytes(content_at, n);  // the prefix read may have moved the window
      crc_after = Crc32(crc_after, c, n);
    }
    switch (static_cast<Opcode>(op)) {
      case Opcode::kHeader: {
        const codec::HeaderRecord h = codec::ParseHeader(c, n, file, content_at);
        info.profile = h.profile;
        info.library = h.library;
        break;
      }
      case Opcode::kSchema: {
        Schema s = codec::ParseSchema(c, n, file, content_at);
        info.schemas[s.id] = std::move(s);
        break;
      }
      case Opcode::kChannel: {
        Channel ch = codec::ParseChannel(c, n, file, content_at);
        info.channels[ch.id] = std::move(ch);
        break;
      }
      case Opcode::kMessage:
        on_message(codec::ParseMessage(c, n, file, content_at), content_at);
        ++info.unchunked_messages;
        break;
      case Opcode::kChunk:
        chunk(pos, c, n);
        break;
      case Opcode::kMetadata:
        info.metadata.push_back(codec::ParseMetadata(c, n, file, content_at));
        break;
      case Opcode::kAttachment: {
        try {
          AttachmentInfo a = codec::ParseAttachment(c, n, file, content_at, options_.verify_crcs);
          a.offset = pos;
          a.length = kRecordPrefixSize + len;
          info.attachments.push_back(std::move(a));
        } catch (const RecordError& e) {
          if (!options_.skip_bad_chunks) throw;
          info.bad_chunks.push_back({pos, e.what()});
        }
        break;
      }
      case Opcode::kDataEnd: {
        ByteReader r(c, n, file, content_at, "Data End");
        const auto stored = r.Int<uint32_t>("data_section_crc");
        // With skipped bad chunks the mismatch is already explained by them.
        if (check_data_crc && stored != 0 && stored != crc && info.bad_chunks.empty()) {
          throw RecordError(file, pos,
                            fmt::format("data section CRC mismatch (Data End says {}, computed "
                                        "{}): some record before it is corrupt; `dofc bag "
                                        "recover {}` keeps every intact record",
                                        Hex(stored), Hex(crc), file));
        }
        ended = true;
        break;
      }
      case Opcode::kFooter:
        ended = true;
        break;
      case Opcode::kMessageIndex:
      case Opcode::kChunkIndex:
      case Opcode::kAttachmentIndex:
      case Opcode::kStatistics:
      case Opcode::kMetadataIndex:
      case Opcode::kSummaryOffset:
        break;  // indexes: a scan rebuilds what it needs
      default:
        ++info.unknown_records;  // the spec: readers skip records they do not know
        break;
    }
    crc = crc_after;
    pos += kRecordPrefixSize + len;
    info.valid_end_offset = pos;
  }
  info.truncated = !ended;
  Statistics& s = info.statistics;
  s.channel_count = static_cast<uint32_t>(info.channels.size());
  s.schema_count = static_cast<uint16_t>(info.schemas.size());
  s.metadata_count = static_cast<uint32_t>(info.metadata.size());
  s.attachment_count = static_cast<uint32_t>(info.attachments.size());
}

void McapReader::ReadMessages(const MessageCallback& callback) const {
  RecordingInfo scratch;
  scratch.file_size = info_.file_size;
  Scan(scratch, &callback, /*check_data_crc=*/false);
}

}  // namespace dofc::record
