// Damaged recordings: CRC mismatches are detected with file, offset and what; a truncated file
// (a recorder killed mid-write) reads up to its last complete chunk at every cut point; recovery
// rewrites it complete; non-MCAP input is refused clearly.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "record/byte_io.hpp"
#include "record/mcap_reader.hpp"
#include "record/mcap_recover.hpp"
#include "record/mcap_writer.hpp"
#include "record/record_error.hpp"

namespace dofc::record {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

// 300 messages of 100 bytes, 2 KiB chunks: ~16 chunks. Returns the bytes; `unclosed` leaves
// the file as a crash would (no Data End, no summary).
std::vector<uint8_t> Make(Compression c, bool unclosed, std::vector<uint64_t>* chunk_ends = nullptr) {
  MemorySink sink;
  WriterOptions o;
  o.compression = c;
  o.chunk_size_bytes = 2048;
  McapWriter w(sink, o);
  const uint16_t ch = w.AddChannel("dofc/x", "cdr", 0);
  std::vector<uint8_t> payload(100);
  uint64_t chunks = 0;
  for (uint32_t i = 0; i < 300; ++i) {
    payload[0] = static_cast<uint8_t>(i);
    w.Write(ch, i, 1000 + i, 900 + i, payload.data(), payload.size());
    if (chunk_ends && w.statistics().chunk_count != chunks) {
      chunks = w.statistics().chunk_count;
      chunk_ends->push_back(sink.Position());
    }
  }
  if (!unclosed) w.Close();
  return sink.bytes();
}

uint64_t CountMessages(const McapReader& r) {
  uint64_t n = 0;
  uint32_t expect = 0;
  r.ReadMessages([&](const MessageView& m, const Channel&) {
    EXPECT_EQ(m.sequence, expect++);  // in order, none skipped inside the readable prefix
    ++n;
  });
  return n;
}

TEST(Damage, ChunkCrcMismatchNamesFileOffsetAndWhat) {
  std::vector<uint8_t> bytes = Make(Compression::kNone, false);
  MemorySource clean(bytes, "clean.mcap");
  const McapReader ok(clean);
  const ChunkIndex third = ok.info().chunk_indexes.at(2);
  // Flip one payload byte in the third chunk's records (uncompressed: the CRC must catch it).
  bytes[third.chunk_start_offset + third.chunk_length - 10] ^= 0x40;
  MemorySource bad(bytes, "bad.mcap");
  const McapReader r(bad);  // the summary is intact
  try {
    r.ReadMessages([](const MessageView&, const Channel&) {});
    FAIL() << "no error for a corrupt chunk";
  } catch (const RecordError& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr("bad.mcap"),
                                HasSubstr("offset " + std::to_string(third.chunk_start_offset)),
                                HasSubstr("chunk CRC mismatch"), HasSubstr("bag recover")));
    EXPECT_EQ(e.offset(), third.chunk_start_offset);
  }
  // A linear scan finds it too, and with skip_bad_chunks keeps the others.
  ReaderOptions skip;
  skip.use_summary = false;
  skip.skip_bad_chunks = true;
  const McapReader tolerant(bad, skip);
  ASSERT_EQ(tolerant.info().bad_chunks.size(), 1u);
  EXPECT_EQ(tolerant.info().bad_chunks[0].offset, third.chunk_start_offset);
  EXPECT_EQ(tolerant.info().chunk_indexes.size(), ok.info().chunk_indexes.size() - 1);
}

TEST(Damage, CorruptZstdAndLz4ChunksAreReportedNotCrashed) {
  for (Compression c : {Compression::kZstd, Compression::kLz4}) {
    std::vector<uint8_t> bytes = Make(c, false);
    const MemorySource clean(bytes, "x");
    const McapReader ok(clean);
    const ChunkIndex first = ok.info().chunk_indexes.at(0);
    for (uint64_t i = first.chunk_length - first.compressed_size; i < first.chunk_length; i += 7) {
      bytes[first.chunk_start_offset + i] ^= 0x5a;
    }
    const MemorySource bad(bytes, "bad.mcap");
    const McapReader r(bad);
    EXPECT_THROW(r.ReadMessages([](const MessageView&, const Channel&) {}), RecordError)
        << CompressionName(c);
  }
}

TEST(Damage, SummaryCrcMismatchIsDetected) {
  std::vector<uint8_t> bytes = Make(Compression::kZstd, false);
  bytes[bytes.size() - 60] ^= 0x01;  // inside the summary offsets
  const MemorySource bad(bytes, "s.mcap");
  EXPECT_THAT([&] { McapReader r(bad); },
              ::testing::ThrowsMessage<RecordError>(
                  AllOf(HasSubstr("s.mcap: offset"), HasSubstr("summary CRC mismatch"))));
}

TEST(Damage, DataSectionCrcMismatchIsDetectedByAScan) {
  std::vector<uint8_t> bytes = Make(Compression::kNone, false);
  bytes[27] ^= 0x01;  // inside the Header's library string: no chunk CRC covers it
  ReaderOptions scan;
  scan.use_summary = false;
  const MemorySource src(bytes, "d.mcap");
  EXPECT_THAT([&] { McapReader r(src, scan); },
              ::testing::ThrowsMessage<RecordError>(HasSubstr("data section CRC mismatch")));
}

TEST(Damage, TruncatedAnywhereReadsUpToTheLastCompleteChunk) {
  std::vector<uint64_t> chunk_ends;
  const std::vector<uint8_t> full = Make(Compression::kZstd, true, &chunk_ends);
  ASSERT_GE(chunk_ends.size(), 10u);
  // Messages per complete chunk, from an uncut scan.
  const MemorySource whole_src(full, "w");
  const McapReader whole(whole_src);
  EXPECT_TRUE(whole.info().truncated);  // never closed
  uint64_t total = 0;
  // Cut at every byte of the last few chunks and at random places elsewhere.
  for (uint64_t cut = 9; cut <= full.size(); cut += (cut > chunk_ends[chunk_ends.size() - 3] ? 1 : 97)) {
    std::vector<uint8_t> part(full.begin(), full.begin() + static_cast<std::ptrdiff_t>(cut));
    const MemorySource src(part, "cut.mcap");
    const McapReader r(src);
    EXPECT_FALSE(r.info().from_summary);
    EXPECT_TRUE(r.info().truncated) << cut;
    EXPECT_FALSE(r.info().truncation.empty());
    size_t complete = 0;
    while (complete < chunk_ends.size() && chunk_ends[complete] <= cut) ++complete;
    EXPECT_GE(r.info().chunk_indexes.size() + 1, complete) << "cut at " << cut;
    EXPECT_LE(r.info().valid_end_offset, cut);
    total = CountMessages(r);
    EXPECT_EQ(total, r.info().statistics.message_count);
  }
  EXPECT_EQ(total, whole.info().statistics.message_count);
}

TEST(Damage, RecoverRewritesATruncatedFileWithASummary) {
  const std::vector<uint8_t> full = Make(Compression::kLz4, true);
  std::vector<uint8_t> part(full.begin(), full.end() - 500);  // cut inside the last chunk
  const MemorySource src(part, "crashed.mcap");
  const McapReader before(src);
  ASSERT_TRUE(before.info().truncated);
  const uint64_t readable = before.info().statistics.message_count;
  ASSERT_GT(readable, 100u);
  MemorySink out("recovered.mcap");
  const RecoverResult res = RecoverMcap(src, out);
  EXPECT_TRUE(res.input_truncated);
  EXPECT_EQ(res.messages, readable);
  const MemorySource rec(out.bytes(), "recovered.mcap");
  const McapReader after(rec);
  EXPECT_TRUE(after.info().from_summary);
  EXPECT_FALSE(after.info().truncated);
  EXPECT_EQ(after.info().statistics.message_count, readable);
  EXPECT_EQ(after.info().channels.at(0).topic, "dofc/x");
  EXPECT_EQ(CountMessages(after), readable);
}

TEST(Damage, NotAnMcapFile) {
  const std::string text = "step,time\n0,0\n";
  const MemorySource src(std::vector<uint8_t>(text.begin(), text.end()), "trajectory.csv");
  EXPECT_THAT([&] { McapReader r(src); },
              ::testing::ThrowsMessage<RecordError>(AllOf(
                  HasSubstr("trajectory.csv: offset 0"), HasSubstr("not an MCAP file"))));
  const MemorySource tiny(std::vector<uint8_t>{0x89, 'M'}, "tiny.mcap");
  EXPECT_THAT([&] { McapReader r(tiny); },
              ::testing::ThrowsMessage<RecordError>(HasSubstr("shorter than the 8-byte magic")));
  EXPECT_THAT([] { FileSource f("/nonexistent/x.mcap"); },
              ::testing::ThrowsMessage<RecordError>(
                  AllOf(HasSubstr("/nonexistent/x.mcap"), HasSubstr("No such file"))));
}

}  // namespace
}  // namespace dofc::record
