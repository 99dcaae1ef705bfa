#include "record/mcap_writer.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>

#include "record/compression.hpp"
#include "record/crc32.hpp"
#include "record/mcap_codec.hpp"
#include "record/record_error.hpp"

namespace dofc::record {

using codec::ByteWriter;

McapWriter::McapWriter(Sink& sink, WriterOptions options)
    : sink_(sink), options_(std::move(options)) {
  Emit(kMagic, kMagicSize);
  scratch_.clear();
  ByteWriter w(scratch_);
  const size_t r = w.BeginRecord(Opcode::kHeader);
  w.String(options_.profile);
  w.String(options_.library);
  w.EndRecord(r);
  Emit(scratch_);
  chunk_.reserve(options_.chunk_size_bytes + (64u << 10));
  chunk_index_file_.reset(std::tmpfile());
}

void McapWriter::KeepChunkIndex(const std::vector<uint8_t>& record) {
  if (!chunk_index_file_) {
    chunk_index_records_.insert(chunk_index_records_.end(), record.begin(), record.end());
    return;
  }
  if (std::fwrite(record.data(), 1, record.size(), chunk_index_file_.get()) != record.size()) {
    throw RecordError(sink_.name(),
                      fmt::format("writing the chunk index to a temporary file failed: {}",
                                  std::strerror(errno)));
  }
}

void McapWriter::AppendChunkIndexes(std::vector<uint8_t>& summary) {
  summary.insert(summary.end(), chunk_index_records_.begin(), chunk_index_records_.end());
  std::FILE* f = chunk_index_file_.get();
  if (f == nullptr) return;
  bool ok = std::fflush(f) == 0 && std::fseek(f, 0, SEEK_SET) == 0;
  uint8_t block[64 << 10];
  for (size_t n = 0; ok && (n = std::fread(block, 1, sizeof block, f)) > 0;) {
    summary.insert(summary.end(), block, block + n);
  }
  if (!ok || std::ferror(f)) {
    throw RecordError(sink_.name(),
                      fmt::format("reading the chunk index back from its temporary file failed: {}",
                                  std::strerror(errno)));
  }
}

void McapWriter::Emit(const void* data, size_t size) {
  if (options_.compute_crcs) data_crc_ = Crc32(data_crc_, data, size);
  sink_.Write(data, size);
}

uint16_t McapWriter::AddSchema(const std::string& name, const std::string& encoding,
                               const std::vector<uint8_t>& data) {
  Schema s{static_cast<uint16_t>(schemas_.size() + 1), name, encoding, data};
  scratch_.clear();
  codec::AppendSchema(scratch_, s);
  Emit(scratch_);
  schemas_.push_back(std::move(s));
  ++stats_.schema_count;
  return schemas_.back().id;
}

uint16_t McapWriter::AddChannel(const std::string& topic, const std::string& message_encoding,
                                uint16_t schema_id,
                                const std::map<std::string, std::string>& metadata) {
  if (schema_id > schemas_.size()) {
    throw std::invalid_argument(
        fmt::format("AddChannel({}): schema id {} was never added", topic, schema_id));
  }
  Channel c{static_cast<uint16_t>(channels_.size()), schema_id, topic, message_encoding, metadata};
  scratch_.clear();
  codec::AppendChannel(scratch_, c);
  Emit(scratch_);
  channels_.push_back(std::move(c));
  chunk_index_.emplace_back();
  channel_counts_.push_back(0);
  ++stats_.channel_count;
  return channels_.back().id;
}

void McapWriter::Write(uint16_t channel_id, uint32_t sequence, uint64_t log_time_ns,
                       uint64_t publish_time_ns, const uint8_t* data, size_t size) {
  if (channel_id >= channels_.size()) {
    throw std::invalid_argument(
        fmt::format("McapWriter::Write: channel {} was never added", channel_id));
  }
  if (chunk_.empty()) {
    chunk_start_ns_ = log_time_ns;
    chunk_end_ns_ = log_time_ns;
  }
  chunk_index_[channel_id].emplace_back(log_time_ns, chunk_.size());
  // The record in one piece: opcode, length, channel, sequence, log time, publish time, data.
  constexpr size_t kFixed = 1 + 8 + 2 + 4 + 8 + 8;
  const size_t at = chunk_.size();
  chunk_.resize(at + kFixed + size);
  uint8_t* p = chunk_.data() + at;
  const auto op = static_cast<uint8_t>(Opcode::kMessage);
  const uint64_t len = 2 + 4 + 8 + 8 + size;
  std::memcpy(p, &op, 1);
  std::memcpy(p + 1, &len, 8);
  std::memcpy(p + 9, &channel_id, 2);
  std::memcpy(p + 11, &sequence, 4);
  std::memcpy(p + 15, &log_time_ns, 8);
  std::memcpy(p + 23, &publish_time_ns, 8);
  if (size > 0) std::memcpy(p + kFixed, data, size);
  chunk_start_ns_ = std::min(chunk_start_ns_, log_time_ns);
  chunk_end_ns_ = std::max(chunk_end_ns_, log_time_ns);
  if (stats_.message_count == 0) {
    stats_.message_start_time_ns = log_time_ns;
    stats_.message_end_time_ns = log_time_ns;
  }
  stats_.message_start_time_ns = std::min(stats_.message_start_time_ns, log_time_ns);
  stats_.message_end_time_ns = std::max(stats_.message_end_time_ns, log_time_ns);
  ++stats_.message_count;
  ++channel_counts_[channel_id];
  if (chunk_.size() >= options_.chunk_size_bytes ||
      (options_.chunk_duration_ns > 0 &&
       chunk_end_ns_ - chunk_start_ns_ >= options_.chunk_duration_ns)) {
    FlushChunk();
  }
}

const Statistics& McapWriter::statistics() const {
  stats_.channel_message_counts.clear();
  for (size_t id = 0; id < channel_counts_.size(); ++id) {
    if (channel_counts_[id] > 0)
      stats_.channel_message_counts[static_cast<uint16_t>(id)] = channel_counts_[id];
  }
  return stats_;
}

void McapWriter::AddMetadata(const Metadata& metadata) {
  scratch_.clear();
  codec::AppendMetadata(scratch_, metadata);
  metadata_indexes_.push_back({sink_.Position(), scratch_.size(), metadata.name});
  Emit(scratch_);
  ++stats_.metadata_count;
}

void McapWriter::AddAttachment(uint64_t log_time_ns, uint64_t create_time_ns,
                               const std::string& name, const std::string& media_type,
                               const uint8_t* data, size_t size) {
  scratch_.clear();
  codec::AppendAttachment(scratch_, log_time_ns, create_time_ns, name, media_type, data, size,
                          options_.compute_crcs);
  AttachmentInfo a;
  a.offset = sink_.Position();
  a.length = scratch_.size();
  a.log_time_ns = log_time_ns;
  a.create_time_ns = create_time_ns;
  a.name = name;
  a.media_type = media_type;
  a.data_size = size;
  attachment_indexes_.push_back(std::move(a));
  Emit(scratch_);
  ++stats_.attachment_count;
}

void McapWriter::FlushChunk() {
  if (chunk_.empty()) {
    sink_.Flush();
    return;
  }
  ChunkIndex ci;
  ci.message_start_time_ns = chunk_start_ns_;
  ci.message_end_time_ns = chunk_end_ns_;
  ci.chunk_start_offset = sink_.Position();
  ci.compression = options_.compression;
  ci.uncompressed_size = chunk_.size();
  const uint32_t crc = options_.compute_crcs ? Crc32(0, chunk_.data(), chunk_.size()) : 0;
  Compress(options_.compression, chunk_.data(), chunk_.size(), compressed_,
           options_.compression_level, sink_.name());
  ci.compressed_size = compressed_.size();
  scratch_.clear();
  ByteWriter w(scratch_);
  const std::string_view comp = CompressionName(options_.compression);
  w.Int(static_cast<uint8_t>(Opcode::kChunk));
  w.Int(static_cast<uint64_t>(8 + 8 + 8 + 4 + 4 + comp.size() + 8 + compressed_.size()));
  w.Int(chunk_start_ns_);
  w.Int(chunk_end_ns_);
  w.Int(static_cast<uint64_t>(chunk_.size()));
  w.Int(crc);
  w.String(comp);
  w.Int(static_cast<uint64_t>(compressed_.size()));
  Emit(scratch_);
  if (options_.compression == Compression::kNone && options_.compute_crcs) {
    // The records are the uncompressed bytes whose CRC we have: no second pass over them.
    data_crc_ = Crc32Combine(data_crc_, crc, compressed_.size());
    sink_.Write(compressed_.data(), compressed_.size());
  } else {
    Emit(compressed_);
  }
  ci.chunk_length = sink_.Position() - ci.chunk_start_offset;
  // One Message Index per channel present in the chunk, in channel order.
  const uint64_t index_start = sink_.Position();
  for (size_t id = 0; id < chunk_index_.size(); ++id) {
    auto& entries = chunk_index_[id];
    if (entries.empty()) continue;
    ci.message_index_offsets[static_cast<uint16_t>(id)] = sink_.Position();
    scratch_.clear();
    ByteWriter mi(scratch_);
    const size_t r = mi.BeginRecord(Opcode::kMessageIndex);
    mi.Int(static_cast<uint16_t>(id));
    mi.Int(static_cast<uint32_t>(entries.size() * 16));
    for (const auto& [t, off] : entries) {
      mi.Int(t);
      mi.Int(off);
    }
    mi.EndRecord(r);
    Emit(scratch_);
    entries.clear();
  }
  ci.message_index_length = sink_.Position() - index_start;
  scratch_.clear();
  codec::AppendChunkIndex(scratch_, ci);
  KeepChunkIndex(scratch_);
  ++stats_.chunk_count;
  chunk_.clear();
  if (options_.flush_each_chunk) sink_.Flush();
}

void McapWriter::Close() {
  if (closed_) return;
  FlushChunk();
  scratch_.clear();
  {
    ByteWriter w(scratch_);
    const size_t r = w.BeginRecord(Opcode::kDataEnd);
    w.Int(options_.compute_crcs ? data_crc_ : uint32_t{0});
    w.EndRecord(r);
  }
  sink_.Write(scratch_.data(), scratch_.size());
  // Summary section: one group per record kind, then the Summary Offsets pointing at them.
  const uint64_t summary_start = sink_.Position();
  std::vector<uint8_t> summary;
  struct Group {
    Opcode op;
    uint64_t start, length;
  };
  std::vector<Group> groups;
  auto group = [&](Opcode op, auto&& append_all) {
    const size_t before = summary.size();
    append_all();
    if (summary.size() > before) {
      groups.push_back({op, summary_start + before, summary.size() - before});
    }
  };
  group(Opcode::kSchema, [&] {
    for (const auto& s : schemas_) codec::AppendSchema(summary, s);
  });
  group(Opcode::kChannel, [&] {
    for (const auto& c : channels_) codec::AppendChannel(summary, c);
  });
  group(Opcode::kStatistics, [&] { codec::AppendStatistics(summary, statistics()); });
  group(Opcode::kChunkIndex, [&] { AppendChunkIndexes(summary); });
  group(Opcode::kAttachmentIndex, [&] {
    for (const auto& a : attachment_indexes_) {
      ByteWriter w(summary);
      const size_t r = w.BeginRecord(Opcode::kAttachmentIndex);
      w.Int(a.offset);
      w.Int(a.length);
      w.Int(a.log_time_ns);
      w.Int(a.create_time_ns);
      w.Int(a.data_size);
      w.String(a.name);
      w.String(a.media_type);
      w.EndRecord(r);
    }
  });
  group(Opcode::kMetadataIndex, [&] {
    for (const auto& m : metadata_indexes_) {
      ByteWriter w(summary);
      const size_t r = w.BeginRecord(Opcode::kMetadataIndex);
      w.Int(m.offset);
      w.Int(m.length);
      w.String(m.name);
      w.EndRecord(r);
    }
  });
  const uint64_t summary_offset_start = summary_start + summary.size();
  {
    ByteWriter w(summary);
    for (const auto& g : groups) {
      const size_t r = w.BeginRecord(Opcode::kSummaryOffset);
      w.Int(static_cast<uint8_t>(g.op));
      w.Int(g.start);
      w.Int(g.length);
      w.EndRecord(r);
    }
    // Footer; its CRC covers the summary from summary_start through summary_offset_start.
    w.Int(static_cast<uint8_t>(Opcode::kFooter));
    w.Int(static_cast<uint64_t>(kFooterContentSize));
    w.Int(summary_start);
    w.Int(summary_offset_start);
    w.Int(options_.compute_crcs ? Crc32(0, summary.data(), summary.size()) : uint32_t{0});
    w.Bytes(kMagic, kMagicSize);
  }
  sink_.Write(summary.data(), summary.size());
  sink_.Flush();
  closed_ = true;
}

}  // namespace dofc::record
