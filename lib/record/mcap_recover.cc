#include "record/mcap_recover.hpp"

#include <fmt/format.h>

#include <cstring>
#include <map>

#include "record/mcap_codec.hpp"
#include "record/record_error.hpp"
#include "record/record_scanner.hpp"

namespace dofc::record {
namespace {

using codec::IsKnownOpcode;
using codec::OpcodeName;
using Prefix = RecordScanner::Prefix;

constexpr uint64_t kNotFound = UINT64_MAX;

// Where an Attachment record's data starts in its content: after log and create times, name,
// media type and the data length.
size_t AttachmentDataAt(const AttachmentInfo& a) {
  return 8 + 8 + 4 + a.name.size() + 4 + a.media_type.size() + 8;
}

// A record of the input that is kept, in file order.
struct Kept {
  uint8_t op;
  uint64_t offset;                        // of the opcode
  uint64_t length;                        // content
  std::map<uint16_t, uint64_t> messages;  // per channel: a message, or a chunk's messages
};

// Pass 1 of RecoverMcap: which records of the input are intact.
class Salvager {
 public:
  Salvager(const Source& in, const ReaderOptions& limits, const RecordingInfo* summary)
      : in_(in), scanner_(in, limits.max_record_bytes), limits_(limits), end_(in.Size()) {
    if (summary != nullptr) {
      summary_schemas_ = summary->schemas;
      summary_channels_ = summary->channels;
    }
  }

  void Run(RecoverResult& result) {
    uint64_t pos = kMagicSize;
    while (true) {
      uint8_t op = 0;
      uint64_t len = 0;
      const Prefix st = scanner_.ReadPrefix(pos, end_, op, len);
      if (st == Prefix::kEnd || st == Prefix::kPartial) {
        result.input_truncated = true;
        result.truncation = st == Prefix::kEnd
                                ? std::string("the file ends without a Data End record")
                                : fmt::format("partial record prefix at offset {} ({} bytes left)",
                                              pos, end_ - pos);
        result.input_valid_bytes = pos;
        return;
      }
      std::string reason;
      if (st == Prefix::kOk) {
        reason = Check(op, pos, len, /*strict=*/false);
        if (reason.empty() && !Plausible(pos + kRecordPrefixSize + len)) {
          // Followed by garbage: the length is probably corrupt. Where the record's own fields
          // end (a longer length reads as padding) may be where the next record starts.
          if (natural_end_ > 0 && natural_end_ < len &&
              Plausible(pos + kRecordPrefixSize + natural_end_)) {
            ++result.lengths_repaired;
            len = natural_end_;
          } else if (!crc_verified_) {
            // A record its own CRC verifies is kept whatever follows it (the next iteration
            // resynchronises); a weaker one is not trusted.
            reason = fmt::format(
                "{} record of {} bytes is followed by no plausible record; its "
                "length is corrupt",
                OpcodeName(op), len);
          }
        }
        if (reason.empty()) {
          Keep(op, pos, len);
          pos += kRecordPrefixSize + len;
          result.input_valid_bytes = pos;
          if (op == static_cast<uint8_t>(Opcode::kDataEnd) ||
              op == static_cast<uint8_t>(Opcode::kFooter)) {
            return;
          }
          continue;
        }
        // Damaged content: its length still holds if a valid record (or the end) follows.
        const uint64_t next = pos + kRecordPrefixSize + len;
        if (ValidAt(next)) {
          Skip(result, pos, next - pos, OpcodeName(op), reason, op);
          pos = next;
          continue;
        }
      } else if (st == Prefix::kPastEnd) {
        reason = fmt::format("{} record claims {} bytes but the file ends {} bytes later",
                             OpcodeName(op), len, end_ - pos - kRecordPrefixSize);
      } else {
        reason = fmt::format("{} record claims {} bytes, more than the limit of {} bytes",
                             OpcodeName(op), len, limits_.max_record_bytes);
      }
      // The length cannot be trusted: look for the next valid record.
      const uint64_t p = FindNext(pos + 1);
      if (p == kNotFound) {
        result.input_truncated = true;
        result.input_valid_bytes = pos;
        if (st == Prefix::kPastEnd && IsKnownOpcode(op)) {
          result.truncation = reason;  // the last record was cut off: a crash, not damage
        } else {
          result.truncation = fmt::format("no valid record after offset {}", pos);
          Skip(result, pos, end_ - pos, "unparsable bytes", reason, 0);
        }
        return;
      }
      ++result.resyncs;
      Skip(result, pos, p - pos, IsKnownOpcode(op) ? OpcodeName(op) : "unparsable bytes",
           reason + fmt::format("; resynchronised at offset {}", p), op);
      pos = p;
    }
  }

  std::vector<Kept> kept;
  std::map<uint16_t, Schema> schemas;
  std::map<uint16_t, Channel> channels;
  codec::HeaderRecord header;

  // The channels and schemas to write: the intact summary's copies win over the data
  // section's (the summary is CRC-checked, a Channel record in the data section is not).
  void Merge(RecoverResult& result) {
    result.summary_used = !summary_channels_.empty() || !summary_schemas_.empty();
    for (auto& [id, s] : summary_schemas_) schemas[id] = s;
    for (auto& [id, c] : summary_channels_) channels[id] = c;
  }

 private:
  void Skip(RecoverResult& result, uint64_t at, uint64_t length, std::string kind,
            const std::string& reason, uint8_t op) {
    ++result.records_skipped;
    if (op == static_cast<uint8_t>(Opcode::kChunk)) ++result.chunks_dropped;
    result.bytes_skipped += length;
    result.skipped.push_back({at, length, std::move(kind), reason});
  }

  // A record that checks (strictly) starts at `p`, or the file ends there.
  bool ValidAt(uint64_t p) {
    if (p == end_) return true;
    uint8_t op = 0;
    uint64_t len = 0;
    const Prefix st = scanner_.ReadPrefix(p, end_, op, len);
    if (st == Prefix::kPartial) return true;  // cut off inside the next prefix
    if (!IsKnownOpcode(op)) return false;
    if (st == Prefix::kPastEnd) return len <= limits_.max_record_bytes;  // the cut-off last one
    return st == Prefix::kOk && Check(op, p, len, /*strict=*/true).empty();
  }

  // The next offset >= from where a strictly valid record starts that is followed by a
  // plausible one; kNotFound if none.
  uint64_t FindNext(uint64_t from) {
    for (uint64_t p = from; p + kRecordPrefixSize <= end_; ++p) {
      const uint8_t op = *scanner_.Bytes(p, 1);
      if (!IsKnownOpcode(op) || op == static_cast<uint8_t>(Opcode::kHeader)) continue;
      uint64_t len = 0;
      uint8_t op2 = 0;
      if (scanner_.ReadPrefix(p, end_, op2, len) != Prefix::kOk) continue;
      if (!Check(op, p, len, /*strict=*/true).empty()) continue;
      // A candidate its CRC verifies needs a plausible successor; a weaker one (a message, a
      // message index) a valid one, so that bytes inside compressed data are not taken for it.
      const uint64_t next = p + kRecordPrefixSize + len;
      if (crc_verified_ ? Plausible(next) : ValidAt(next)) return p;
    }
    return kNotFound;
  }

  // A record could start at `p`: the end of the file, a cut-off prefix, a length that fits
  // (any opcode: unknown ones are legal), or a known record cut off by the end of the file.
  bool Plausible(uint64_t p) {
    uint8_t op = 0;
    uint64_t len = 0;
    const Prefix st = scanner_.ReadPrefix(p, end_, op, len);
    return st == Prefix::kEnd || st == Prefix::kPartial || st == Prefix::kOk ||
           (st == Prefix::kPastEnd && IsKnownOpcode(op) && len <= limits_.max_record_bytes);
  }

  bool KnownChannel(uint16_t id) const {
    return channels.count(id) || summary_channels_.count(id) || chunk_channels_.count(id);
  }

  // Empty if the record at `pos` is intact; else why not. Strict (resynchronising): unknown
  // opcodes and messages on unknown channels are refused too.
  std::string Check(uint8_t op, uint64_t pos, uint64_t len, bool strict) {
    const std::string& file = in_.name();
    const uint64_t at = pos + kRecordPrefixSize;
    const auto n = static_cast<size_t>(len);
    chunk_schemas_.clear();
    chunk_channels_.clear();
    chunk_messages_.clear();
    crc_verified_ = false;
    natural_end_ = 0;
    try {
      const uint8_t* c = scanner_.Bytes(at, n);
      switch (static_cast<Opcode>(op)) {
        case Opcode::kHeader:
          codec::ParseHeader(c, n, file, at);
          return "";
        case Opcode::kSchema: {
          const Schema sc = codec::ParseSchema(c, n, file, at);
          if (sc.id == 0) return "schema id 0 is reserved";
          natural_end_ = 2 + 4 + sc.name.size() + 4 + sc.encoding.size() + 4 + sc.data.size();
          return "";
        }
        case Opcode::kChannel:
          codec::ParseChannel(c, n, file, at);
          return "";
        case Opcode::kMessage: {
          const MessageView m = codec::ParseMessage(c, n, file, at);
          if (strict && !KnownChannel(m.channel_id)) return "message on an unknown channel";
          return "";
        }
        case Opcode::kChunk: {
          const codec::ChunkHeader h = codec::ParseChunk(c, n, file, at);
          codec::DecompressChunk(h, limits_.max_chunk_bytes, true, plain_, file, pos);
          codec::ForEachChunkRecord(
              plain_, file, pos, [&](uint8_t iop, const uint8_t* r, size_t rn, size_t) {
                if (iop == static_cast<uint8_t>(Opcode::kSchema)) {
                  Schema s = codec::ParseSchema(r, rn, file, pos);
                  chunk_schemas_[s.id] = std::move(s);
                } else if (iop == static_cast<uint8_t>(Opcode::kChannel)) {
                  Channel ch = codec::ParseChannel(r, rn, file, pos);
                  chunk_channels_[ch.id] = std::move(ch);
                } else if (iop == static_cast<uint8_t>(Opcode::kMessage)) {
                  ++chunk_messages_[codec::ParseMessage(r, rn, file, pos).channel_id];
                }
              });
          crc_verified_ = h.uncompressed_crc != 0;
          natural_end_ = static_cast<uint64_t>(h.records + h.records_size - c);
          if (h.uncompressed_crc == 0 && h.compression == Compression::kNone && strict &&
              plain_.empty()) {
            return "an empty chunk without CRC";
          }
          return "";
        }
        case Opcode::kMessageIndex: {
          codec::ByteReader r(c, n, file, at, "Message Index");
          r.Int<uint16_t>("channel_id");
          const auto bytes = r.Int<uint32_t>("records length");
          if (bytes % 16 != 0 || bytes > r.remaining()) return "bad records length";
          return "";
        }
        case Opcode::kAttachment: {
          const AttachmentInfo a = codec::ParseAttachment(c, n, file, at, true);
          uint32_t crc = 0;
          std::memcpy(&crc, c + AttachmentDataAt(a) + a.data_size, 4);  // parsed: in bounds
          crc_verified_ = crc != 0;
          natural_end_ = AttachmentDataAt(a) + a.data_size + 4;
          return "";
        }
        case Opcode::kMetadata:
          codec::ParseMetadata(c, n, file, at);
          return "";
        case Opcode::kDataEnd:
          return n >= 4 ? "" : "Data End shorter than its CRC";
        case Opcode::kFooter:
          return n >= kFooterContentSize ? "" : "Footer shorter than its fields";
        case Opcode::kChunkIndex:
          codec::ParseChunkIndex(c, n, file, at);
          return "";
        case Opcode::kStatistics:
          codec::ParseStatistics(c, n, file, at);
          return "";
        case Opcode::kMetadataIndex:
          codec::ParseMetadataIndex(c, n, file, at);
          return "";
        case Opcode::kAttachmentIndex:
          codec::ParseAttachmentIndex(c, n, file, at);
          return "";
        case Opcode::kSummaryOffset:
          return n >= 17 ? "" : "Summary Offset shorter than its fields";
      }
      return strict ? "unknown opcode" : "";  // the spec: skip records of unknown opcodes
    } catch (const RecordError& e) {
      return e.what();
    }
  }

  // Registers a record that checked (Check was called on it last).
  void Keep(uint8_t op, uint64_t pos, uint64_t len) {
    const std::string& file = in_.name();
    const uint64_t at = pos + kRecordPrefixSize;
    Kept k{op, pos, len, {}};
    switch (static_cast<Opcode>(op)) {
      case Opcode::kHeader:
        header = codec::ParseHeader(scanner_.Bytes(at, len), len, file, at);
        return;
      case Opcode::kSchema: {
        Schema s = codec::ParseSchema(scanner_.Bytes(at, len), len, file, at);
        schemas.emplace(s.id, std::move(s));
        return;
      }
      case Opcode::kChannel: {
        Channel c = codec::ParseChannel(scanner_.Bytes(at, len), len, file, at);
        channels.emplace(c.id, std::move(c));
        return;
      }
      case Opcode::kMessage:
        ++k.messages[codec::ParseMessage(scanner_.Bytes(at, len), len, file, at).channel_id];
        break;
      case Opcode::kChunk:
        for (auto& [id, s] : chunk_schemas_) schemas.emplace(id, std::move(s));
        for (auto& [id, c] : chunk_channels_) channels.emplace(id, std::move(c));
        k.messages = chunk_messages_;
        break;
      case Opcode::kMetadata:
      case Opcode::kAttachment:
        break;
      default:
        return;  // indexes, Data End, Footer, unknown records: rebuilt or not needed
    }
    kept.push_back(std::move(k));
  }

  const Source& in_;
  RecordScanner scanner_;
  ReaderOptions limits_;
  uint64_t end_;
  std::map<uint16_t, Schema> summary_schemas_;
  std::map<uint16_t, Channel> summary_channels_;
  std::vector<uint8_t> plain_;
  std::map<uint16_t, Schema> chunk_schemas_;
  std::map<uint16_t, Channel> chunk_channels_;
  std::map<uint16_t, uint64_t> chunk_messages_;
  bool crc_verified_ = false;  // the record Check passed last carried a CRC that matched
  uint64_t natural_end_ = 0;   // where its fields end in its content (0: unknown)
};

}  // namespace

RecoverResult RecoverMcap(const Source& input, Sink& output, const WriterOptions& options,
                          const ReaderOptions& limits) {
  const std::string& file = input.name();
  std::vector<uint8_t> magic;
  if (input.Size() < kMagicSize) {
    throw RecordError(file, 0,
                      fmt::format("not an MCAP file: {} bytes, shorter than the "
                                  "8-byte magic; nothing to recover",
                                  input.Size()));
  }
  input.Read(0, kMagicSize, magic);
  if (std::memcmp(magic.data(), kMagic, kMagicSize) != 0) {
    throw RecordError(file, 0,
                      "not an MCAP file: the first 8 bytes are not the MCAP magic; "
                      "nothing to recover");
  }
  // An intact summary (CRC checked) supplies schemas and channels whose data-section copies
  // are damaged; a damaged or incomplete one is ignored.
  std::unique_ptr<McapReader> summary;
  try {
    ReaderOptions ro = limits;
    ro.verify_crcs = true;
    summary = std::make_unique<McapReader>(input, ro);
    if (!summary->info().from_summary) summary.reset();
  } catch (const RecordError&) {
    summary.reset();
  }
  RecoverResult result;
  Salvager s(input, limits, summary ? &summary->info() : nullptr);
  s.Run(result);
  s.Merge(result);

  uint64_t salvageable = 0;
  bool channel_lost = false;  // messages whose Channel record is gone
  for (const Kept& k : s.kept) {
    for (const auto& [id, n] : k.messages) {
      if (s.channels.count(id)) {
        salvageable += n;
      } else {
        channel_lost = true;
      }
    }
  }
  const bool damaged = result.input_truncated || !result.skipped.empty() || channel_lost;
  if (salvageable == 0 && damaged) {
    const uint64_t at =
        !result.skipped.empty() ? result.skipped.front().offset : result.input_valid_bytes;
    throw RecordError(
        file, at,
        fmt::format("nothing to recover: no intact message in the file ({}{}); "
                    "no output written",
                    result.truncation.empty() ? "" : result.truncation,
                    result.skipped.empty()
                        ? ""
                        : fmt::format("{}{} damaged records", result.truncation.empty() ? "" : "; ",
                                      result.skipped.size())));
  }

  WriterOptions wo = options;
  wo.profile = s.header.profile;
  McapWriter writer(output, wo);
  std::map<uint16_t, uint16_t> schema_id;
  for (const auto& [id, sc] : s.schemas) {
    schema_id[id] = writer.AddSchema(sc.name, sc.encoding, sc.data);
    ++result.schemas;
  }
  std::map<uint16_t, uint16_t> channel_id;
  for (const auto& [id, c] : s.channels) {
    const auto it = schema_id.find(c.schema_id);
    channel_id[id] = writer.AddChannel(
        c.topic, c.message_encoding, it == schema_id.end() ? uint16_t{0} : it->second, c.metadata);
    ++result.channels;
  }
  RecordScanner scanner(input, limits.max_record_bytes);
  std::vector<uint8_t> plain;
  auto write = [&](const MessageView& m) {
    const auto it = channel_id.find(m.channel_id);
    if (it == channel_id.end()) {
      ++result.unknown_channel_messages;
      return;
    }
    writer.Write(it->second, m.sequence, m.log_time_ns, m.publish_time_ns, m.data, m.size);
    ++result.messages;
  };
  for (const Kept& k : s.kept) {
    const uint64_t at = k.offset + kRecordPrefixSize;
    const auto n = static_cast<size_t>(k.length);
    const uint8_t* c = scanner.Bytes(at, n);
    switch (static_cast<Opcode>(k.op)) {
      case Opcode::kMessage:
        write(codec::ParseMessage(c, n, file, at));
        break;
      case Opcode::kChunk: {
        const codec::ChunkHeader h = codec::ParseChunk(c, n, file, at);
        codec::DecompressChunk(h, limits.max_chunk_bytes, true, plain, file, k.offset);
        codec::ForEachChunkRecord(plain, file, k.offset,
                                  [&](uint8_t op, const uint8_t* r, size_t rn, size_t) {
                                    if (op == static_cast<uint8_t>(Opcode::kMessage)) {
                                      write(codec::ParseMessage(r, rn, file, k.offset));
                                    }
                                  });
        ++result.chunks_kept;
        break;
      }
      case Opcode::kMetadata:
        writer.AddMetadata(codec::ParseMetadata(c, n, file, at));
        ++result.metadata;
        break;
      case Opcode::kAttachment: {
        const AttachmentInfo a = codec::ParseAttachment(c, n, file, at, true);
        writer.AddAttachment(a.log_time_ns, a.create_time_ns, a.name, a.media_type,
                             c + AttachmentDataAt(a), static_cast<size_t>(a.data_size));
        ++result.attachments;
        break;
      }
      default:
        break;
    }
  }
  writer.Close();
  return result;
}

}  // namespace dofc::record
