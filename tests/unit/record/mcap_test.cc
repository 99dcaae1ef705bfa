// MCAP writer and reader: round trips in every compression, through the summary and by a
// linear scan, and a golden file assembled by hand from the spec (independently of the writer).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

#include "record/byte_io.hpp"
#include "record/crc32.hpp"
#include "record/mcap_reader.hpp"
#include "record/mcap_writer.hpp"
#include "record/record_error.hpp"

namespace dofc::record {
namespace {

struct Got {
  uint16_t channel;
  uint32_t sequence;
  uint64_t log_time, publish_time;
  std::vector<uint8_t> data;
  bool operator==(const Got&) const = default;
};

std::vector<Got> ReadAll(const McapReader& r) {
  std::vector<Got> out;
  r.ReadMessages([&](const MessageView& m, const Channel& c) {
    EXPECT_EQ(c.id, m.channel_id);
    out.push_back({m.channel_id, m.sequence, m.log_time_ns, m.publish_time_ns,
                   std::vector<uint8_t>(m.data, m.data + m.size)});
  });
  return out;
}

// Writes `n` messages on two channels with sizes 0..299 bytes (pseudo-random content).
std::vector<Got> WriteSample(McapWriter& w, int n) {
  const uint16_t s = w.AddSchema("pkg.A", "protobuf", {1, 2, 3});
  const uint16_t a = w.AddChannel("dofc/a", "protobuf", s, {{"qos", "reliable"}});
  const uint16_t b = w.AddChannel("dofc/b", "cdr", 0);
  std::vector<Got> sent;
  uint32_t x = 12345;
  for (int i = 0; i < n; ++i) {
    Got g{i % 3 == 0 ? b : a, static_cast<uint32_t>(i), 1'700'000'000'000'000'000ULL + 1000ULL * static_cast<uint64_t>(i),
          1'700'000'000'000'000'000ULL + 1000ULL * static_cast<uint64_t>(i) - 50, {}};
    g.data.resize(static_cast<size_t>(i % 300));
    for (auto& byte : g.data) {
      x = x * 1103515245u + 12345u;
      byte = static_cast<uint8_t>(x >> 24);
    }
    w.Write(g.channel, g.sequence, g.log_time, g.publish_time, g.data.data(), g.data.size());
    sent.push_back(std::move(g));
  }
  return sent;
}

TEST(Crc32, MatchesTheStandardCheckValue) {
  const std::string s = "123456789";
  EXPECT_EQ(Crc32(0, s.data(), s.size()), 0xCBF43926u);
  // Incremental over any split equals one pass.
  EXPECT_EQ(Crc32(Crc32(0, s.data(), 4), s.data() + 4, 5), 0xCBF43926u);
  EXPECT_EQ(Crc32(0, nullptr, 0), 0u);
}

class RoundTrip : public ::testing::TestWithParam<Compression> {};

TEST_P(RoundTrip, EveryMessageBackThroughTheSummaryAndByAScan) {
  MemorySink sink;
  WriterOptions o;
  o.compression = GetParam();
  o.chunk_size_bytes = 4096;  // many chunks
  McapWriter w(sink, o);
  const std::vector<Got> sent = WriteSample(w, 2000);
  w.AddMetadata({"dofc.recording", {{"lost", "0"}}});
  w.Close();
  EXPECT_GT(w.statistics().chunk_count, 10u);

  const MemorySource src(sink.bytes(), "rt.mcap");
  const McapReader indexed(src);
  const RecordingInfo& info = indexed.info();
  EXPECT_TRUE(info.from_summary);
  EXPECT_FALSE(info.truncated);
  ASSERT_EQ(info.channels.size(), 2u);
  EXPECT_EQ(info.channels.at(0).topic, "dofc/a");
  EXPECT_EQ(info.channels.at(0).metadata.at("qos"), "reliable");
  EXPECT_EQ(info.channels.at(1).message_encoding, "cdr");
  ASSERT_EQ(info.schemas.size(), 1u);
  EXPECT_EQ(info.schemas.at(1).data, (std::vector<uint8_t>{1, 2, 3}));
  EXPECT_EQ(info.statistics.message_count, 2000u);
  EXPECT_EQ(info.statistics.channel_message_counts.at(1), 667u);  // i % 3 == 0
  EXPECT_EQ(info.statistics.message_start_time_ns, sent.front().log_time);
  EXPECT_EQ(info.statistics.message_end_time_ns, sent.back().log_time);
  EXPECT_EQ(info.chunk_indexes.size(), info.statistics.chunk_count);
  ASSERT_EQ(info.metadata.size(), 1u);
  EXPECT_EQ(info.metadata[0].values.at("lost"), "0");
  for (const auto& ci : info.chunk_indexes) {
    EXPECT_EQ(ci.compression, GetParam());
    if (GetParam() != Compression::kNone) {
      EXPECT_LT(ci.compressed_size, ci.uncompressed_size);
    }
  }
  EXPECT_EQ(ReadAll(indexed), sent);

  ReaderOptions scan;
  scan.use_summary = false;
  const McapReader linear(src, scan);
  EXPECT_FALSE(linear.info().from_summary);
  EXPECT_FALSE(linear.info().truncated);
  EXPECT_EQ(linear.info().statistics.message_count, 2000u);
  EXPECT_EQ(linear.info().statistics.chunk_count, w.statistics().chunk_count);
  EXPECT_EQ(linear.info().metadata.size(), 1u);
  EXPECT_EQ(ReadAll(linear), sent);
}

INSTANTIATE_TEST_SUITE_P(Compressions, RoundTrip,
                         ::testing::Values(Compression::kNone, Compression::kZstd,
                                           Compression::kLz4),
                         [](const auto& p) {
                           return std::string(p.param == Compression::kNone ? "none"
                                              : p.param == Compression::kZstd ? "zstd"
                                                                               : "lz4");
                         });

TEST(RoundTripFile, ThroughAFileSinkAndSource) {
  char tmpl[] = "/tmp/dofc-record-XXXXXX";
  ASSERT_NE(mkdtemp(tmpl), nullptr);
  const std::string path = std::string(tmpl) + "/f.mcap";
  std::vector<Got> sent;
  {
    FileSink sink(path, 1000);  // smaller than a chunk: exercises the buffer bypass
    McapWriter w(sink);
    sent = WriteSample(w, 500);
    w.Close();
    sink.Close(/*sync=*/true);
  }
  const FileSource src(path);
  const McapReader r(src);
  EXPECT_TRUE(r.info().from_summary);
  EXPECT_EQ(r.info().library, "dofc-record");
  EXPECT_EQ(ReadAll(r), sent);
  std::remove(path.c_str());
  std::remove(tmpl);
}

// Assembled by hand from the spec with Python's struct and zlib.crc32, not by McapWriter:
// magic, Header("", "golden"), Schema 1 "T"/protobuf/{0x0a,0x00}, Channel 0 "t" on schema 1,
// one uncompressed Chunk with Message(channel 0, seq 7, log 1000, publish 900, {0x08,0x01}),
// its Message Index, Data End(CRC), summary (Schema, Channel, Statistics, Chunk Index),
// Summary Offsets for the four groups, Footer(CRC), magic.
const char* const kGolden[] = {
    "894d434150300d0a010e000000000000000000000006000000676f6c64656e03",
    "1900000000000000010001000000540800000070726f746f627566020000000a",
    "000419000000000000000000010001000000740800000070726f746f62756600",
    "000000064900000000000000e803000000000000e80300000000000021000000",
    "0000000036790668000000002100000000000000051800000000000000000007",
    "000000e803000000000000840300000000000008010716000000000000000000",
    "10000000e80300000000000000000000000000000f0400000000000000db2f31",
    "94031900000000000000010001000000540800000070726f746f627566020000",
    "000a000419000000000000000000010001000000740800000070726f746f6275",
    "66000000000b3800000000000000010000000000000001000100000000000000",
    "0000000001000000e803000000000000e8030000000000000a00000000000100",
    "000000000000084a00000000000000e803000000000000e80300000000000063",
    "0000000000000052000000000000000a0000000000b5000000000000001f0000",
    "000000000000000000210000000000000021000000000000000e110000000000",
    "000003e10000000000000022000000000000000e110000000000000004030100",
    "000000000022000000000000000e11000000000000000b250100000000000041",
    "000000000000000e110000000000000008660100000000000053000000000000",
    "00021400000000000000e100000000000000b901000000000000e006bf87894d",
    "434150300d0a"};

std::vector<uint8_t> GoldenBytes() {
  std::vector<uint8_t> out;
  for (const char* line : kGolden) {
    for (const char* p = line; p[0] != '\0' && p[1] != '\0'; p += 2) {
      out.push_back(static_cast<uint8_t>(std::stoul(std::string(p, 2), nullptr, 16)));
    }
  }
  return out;
}

TEST(Golden, WriterProducesTheHandAssembledBytes) {
  MemorySink sink;
  WriterOptions o;
  o.compression = Compression::kNone;
  o.library = "golden";
  McapWriter w(sink, o);
  const uint16_t s = w.AddSchema("T", "protobuf", {0x0a, 0x00});
  const uint16_t c = w.AddChannel("t", "protobuf", s);
  const uint8_t payload[] = {0x08, 0x01};
  w.Write(c, 7, 1000, 900, payload, sizeof payload);
  w.Close();
  const std::vector<uint8_t> golden = GoldenBytes();
  ASSERT_EQ(golden.size(), 582u);
  ASSERT_EQ(sink.bytes().size(), golden.size());
  for (size_t i = 0; i < golden.size(); ++i) {
    ASSERT_EQ(sink.bytes()[i], golden[i]) << "first difference at byte " << i;
  }
}

TEST(Golden, ReaderReadsTheHandAssembledFile) {
  const MemorySource src(GoldenBytes(), "golden.mcap");
  const McapReader r(src);
  EXPECT_TRUE(r.info().from_summary);
  EXPECT_EQ(r.info().library, "golden");
  EXPECT_EQ(r.info().channels.at(0).topic, "t");
  EXPECT_EQ(r.info().schemas.at(1).name, "T");
  const auto got = ReadAll(r);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0], (Got{0, 7, 1000, 900, {0x08, 0x01}}));
}

}  // namespace
}  // namespace dofc::record
