// The reader follows the spec where the summary is optional: files assembled record by record
// (with the codec's encoders, not McapWriter's layout) without Statistics, without repeated
// channels, with messages outside and inside chunks, with padding, unknown opcodes, attachments
// and metadata; and every length is bounded before allocation.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "record/byte_io.hpp"
#include "record/compression.hpp"
#include "record/crc32.hpp"
#include "record/mcap_codec.hpp"
#include "record/mcap_reader.hpp"
#include "record/mcap_writer.hpp"
#include "record/record_error.hpp"

namespace dofc::record {
namespace {

using codec::ByteWriter;
using ::testing::AllOf;
using ::testing::HasSubstr;

// Assembles a file: data-section records, then optionally a summary, footer and magic.
class FileBuilder {
 public:
  FileBuilder() {
    ByteWriter w(bytes_);
    w.Bytes(kMagic, kMagicSize);
    const size_t r = w.BeginRecord(Opcode::kHeader);
    w.String("");
    w.String("hand");
    w.EndRecord(r);
  }
  std::vector<uint8_t>& bytes() { return bytes_; }
  uint64_t size() const { return bytes_.size(); }
  // A message record, `pad` extra bytes are part of its data (a message's data is the rest).
  void Message(uint16_t channel, uint32_t seq, uint64_t t, std::vector<uint8_t>* into = nullptr) {
    std::vector<uint8_t>& out = into != nullptr ? *into : bytes_;
    ByteWriter w(out);
    const size_t r = w.BeginRecord(Opcode::kMessage);
    w.Int(channel);
    w.Int(seq);
    w.Int(t);
    w.Int(t - 1);
    w.Int(static_cast<uint8_t>(seq));
    w.EndRecord(r);
  }
  void Channel(uint16_t id, const std::string& topic, std::vector<uint8_t>* into = nullptr) {
    codec::AppendChannel(into != nullptr ? *into : bytes_,
                         record::Channel{id, 0, topic, "json", {}});
  }
  // A chunk of `records` (uncompressed or zstd), with `pad` trailing bytes in its record.
  void Chunk(const std::vector<uint8_t>& records, Compression c, size_t pad = 0,
             uint64_t claimed_size = 0) {
    std::vector<uint8_t> data;
    Compress(c, records.data(), records.size(), data, 1, "t");
    ByteWriter w(bytes_);
    const size_t r = w.BeginRecord(Opcode::kChunk);
    w.Int(uint64_t{0});
    w.Int(uint64_t{0});
    w.Int(claimed_size != 0 ? claimed_size : static_cast<uint64_t>(records.size()));
    w.Int(Crc32(0, records.data(), records.size()));
    w.String(CompressionName(c));
    w.Int(static_cast<uint64_t>(data.size()));
    w.Bytes(data.data(), data.size());
    for (size_t i = 0; i < pad; ++i) w.Int(uint8_t{0xAB});
    w.EndRecord(r);
  }
  void Unknown(uint8_t op, size_t n) {
    ByteWriter w(bytes_);
    w.Int(op);
    w.Int(static_cast<uint64_t>(n));
    for (size_t i = 0; i < n; ++i) w.Int(static_cast<uint8_t>(i));
  }
  // Data End, then `summary` records (may be empty: no summary), footer, magic.
  std::vector<uint8_t> Finish(const std::vector<uint8_t>& summary) {
    ByteWriter w(bytes_);
    const size_t r = w.BeginRecord(Opcode::kDataEnd);
    w.Int(uint32_t{0});
    w.EndRecord(r);
    const uint64_t summary_start = summary.empty() ? 0 : bytes_.size();
    w.Bytes(summary.data(), summary.size());
    w.Int(static_cast<uint8_t>(Opcode::kFooter));
    w.Int(static_cast<uint64_t>(kFooterContentSize));
    w.Int(summary_start);
    w.Int(uint64_t{0});
    w.Int(uint32_t{0});  // no summary CRC
    w.Bytes(kMagic, kMagicSize);
    return bytes_;
  }

 private:
  std::vector<uint8_t> bytes_;
};

std::vector<uint32_t> Sequences(const McapReader& r) {
  std::vector<uint32_t> s;
  r.ReadMessages([&](const MessageView& m, const Channel&) { s.push_back(m.sequence); });
  return s;
}

TEST(Spec, SummaryWithoutStatisticsOrChannelsIsCompletedFromTheDataSection) {
  FileBuilder b;
  std::vector<uint8_t> chunk;
  b.Channel(3, "/in/chunk", &chunk);  // a channel defined only inside a chunk
  b.Message(3, 1, 100, &chunk);
  b.Message(3, 2, 110, &chunk);
  b.Chunk(chunk, Compression::kZstd);
  b.Channel(5, "/outside");
  b.Message(5, 3, 120);  // unchunked, alongside the chunked ones
  std::vector<uint8_t> summary;
  ChunkIndex ci;  // a chunk index only: no Statistics, no Channel records
  ci.chunk_start_offset = 8 + 9 + 12;
  codec::AppendChunkIndex(summary, ci);
  const MemorySource src(b.Finish(summary), "nostats.mcap");
  const McapReader r(src);
  EXPECT_TRUE(r.info().has_summary);
  EXPECT_FALSE(r.info().from_summary);
  EXPECT_THAT(r.info().summary_gaps, HasSubstr("no Statistics record"));
  EXPECT_EQ(r.info().statistics.message_count, 3u);
  EXPECT_EQ(r.info().statistics.channel_message_counts.at(3), 2u);
  EXPECT_EQ(r.info().statistics.channel_message_counts.at(5), 1u);
  EXPECT_EQ(r.info().channels.at(3).topic, "/in/chunk");
  EXPECT_EQ(r.info().channels.at(5).topic, "/outside");
  EXPECT_EQ(r.info().unchunked_messages, 1u);
  EXPECT_FALSE(r.info().truncated);
  EXPECT_EQ(Sequences(r), (std::vector<uint32_t>{1, 2, 3}));
}

TEST(Spec, StatisticsWithoutChannelRecordsAreNotTrustedForTheChannelList) {
  FileBuilder b;
  b.Channel(0, "/a");
  b.Message(0, 1, 100);
  std::vector<uint8_t> summary;
  Statistics st;
  st.message_count = 1;
  st.channel_count = 1;
  st.channel_message_counts[0] = 1;
  codec::AppendStatistics(summary, st);
  const MemorySource src(b.Finish(summary), "stats-only.mcap");
  const McapReader r(src);
  EXPECT_FALSE(r.info().from_summary);
  EXPECT_THAT(r.info().summary_gaps, HasSubstr("0 of 1 Channel records"));
  ASSERT_EQ(r.info().channels.size(), 1u);
  EXPECT_EQ(r.info().channels.at(0).topic, "/a");
  EXPECT_EQ(Sequences(r), (std::vector<uint32_t>{1}));
}

TEST(Spec, PaddingUnknownOpcodesAttachmentsAndMetadata) {
  FileBuilder b;
  b.Channel(1, "/p");
  b.Unknown(0x80, 7);  // private opcode
  b.Unknown(0x42, 0);  // reserved opcode, empty
  std::vector<uint8_t> chunk;
  b.Message(1, 1, 100, &chunk);
  b.Chunk(chunk, Compression::kNone, /*pad=*/5);
  b.Message(1, 2, 200);
  std::vector<uint8_t>& out = b.bytes();
  const std::vector<uint8_t> att = {'h', 'i'};
  codec::AppendAttachment(out, 5, 4, "notes.txt", "text/plain", att.data(), att.size(), true);
  codec::AppendMetadata(out, Metadata{"run", {{"k", "v"}}});
  // Pad the metadata record: three bytes past its fields, inside its length.
  uint64_t len;
  const size_t md_at = out.size() - (9 + 4 + 3 + 4 + 4 + 1 + 4 + 1);
  std::memcpy(&len, out.data() + md_at + 1, 8);
  len += 3;
  std::memcpy(out.data() + md_at + 1, &len, 8);
  out.insert(out.end(), {1, 2, 3});
  const MemorySource src(b.Finish({}), "pad.mcap");
  const McapReader r(src);
  EXPECT_FALSE(r.info().truncated) << r.info().truncation;
  EXPECT_EQ(r.info().unknown_records, 2u);
  EXPECT_EQ(r.info().statistics.message_count, 2u);
  ASSERT_EQ(r.info().attachments.size(), 1u);
  EXPECT_EQ(r.info().attachments[0].name, "notes.txt");
  EXPECT_EQ(r.info().attachments[0].media_type, "text/plain");
  EXPECT_EQ(r.info().attachments[0].data_size, 2u);
  ASSERT_EQ(r.info().metadata.size(), 1u);
  EXPECT_EQ(r.info().metadata[0].values.at("k"), "v");
  EXPECT_EQ(Sequences(r), (std::vector<uint32_t>{1, 2}));
}

TEST(Spec, AttachmentsAreListedThroughTheSummaryToo) {
  MemorySink sink;
  McapWriter w(sink);
  const std::vector<uint8_t> data(1000, 7);
  w.AddAttachment(10, 9, "calib.bin", "application/octet-stream", data.data(), data.size());
  w.Close();
  const MemorySource src(sink.bytes(), "a.mcap");
  const McapReader r(src);
  EXPECT_TRUE(r.info().from_summary);
  ASSERT_EQ(r.info().attachments.size(), 1u);
  EXPECT_EQ(r.info().attachments[0].name, "calib.bin");
  EXPECT_EQ(r.info().attachments[0].data_size, 1000u);
  ReaderOptions scan;
  scan.use_summary = false;
  const McapReader s(src, scan);
  ASSERT_EQ(s.info().attachments.size(), 1u);
  EXPECT_EQ(s.info().attachments[0].offset, r.info().attachments[0].offset);
}

TEST(Limits, AHugeUncompressedSizeIsRefusedWithItsOffsetBeforeAllocating) {
  FileBuilder b;
  b.Channel(1, "/x");
  std::vector<uint8_t> chunk;
  b.Message(1, 1, 100, &chunk);
  const uint64_t at = b.size();
  b.Chunk(chunk, Compression::kZstd, 0, uint64_t{1} << 34);
  const MemorySource src(b.Finish({}), "huge.mcap");
  EXPECT_THAT([&] { McapReader r(src); },
              ::testing::ThrowsMessage<RecordError>(
                  AllOf(HasSubstr("huge.mcap: offset " + std::to_string(at)),
                        HasSubstr("17179869184 uncompressed bytes"), HasSubstr("limit"))));
}

TEST(Limits, ARecordLongerThanTheLimitIsRefusedAndOnePastTheEndIsATruncation) {
  FileBuilder b;
  b.Channel(1, "/x");
  const uint64_t at = b.size();
  b.Unknown(0x81, 5000);
  std::vector<uint8_t> bytes = b.Finish({});
  const MemorySource src(bytes, "long.mcap");
  ReaderOptions small;
  small.max_record_bytes = 4096;
  EXPECT_THAT([&] { McapReader r(src, small); },
              ::testing::ThrowsMessage<RecordError>(AllOf(HasSubstr("offset " + std::to_string(at)),
                                                          HasSubstr("claims 5000"),
                                                          HasSubstr("max_record_bytes"))));
  // A length past the end of the file allocates nothing: the file reads as truncated there.
  const uint64_t huge = uint64_t{1} << 60;
  std::memcpy(bytes.data() + at + 1, &huge, 8);
  const MemorySource cut(bytes, "cut.mcap");
  const McapReader r(cut);
  EXPECT_TRUE(r.info().truncated);
  EXPECT_EQ(r.info().valid_end_offset, at);
  EXPECT_THAT(r.info().truncation, HasSubstr("claims 1152921504606846976 bytes"));
}

}  // namespace
}  // namespace dofc::record
