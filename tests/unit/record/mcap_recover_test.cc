// RecoverMcap salvages: a file cut at every record boundary keeps every complete chunk (or
// refuses when nothing is left), seeded single-byte flips in every record type keep every
// message outside the damaged record, a corrupted length is resynchronised, a hostile size is
// refused without allocating, and the report counts what was left out.
#include "record/mcap_recover.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <map>
#include <random>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "record/byte_io.hpp"
#include "record/mcap_codec.hpp"
#include "record/mcap_reader.hpp"
#include "record/mcap_writer.hpp"
#include "record/record_error.hpp"

namespace dofc::record {
namespace {

using ::testing::HasSubstr;
using Key = std::tuple<std::string, uint32_t, std::vector<uint8_t>>;  // topic, sequence, data

// A recording like the recorder's: two schemas, three channels, ~20 zstd/none chunks, a
// metadata record and an attachment. `closed` false: as a crash leaves it.
std::vector<uint8_t> Make(Compression c, bool closed = true) {
  MemorySink sink;
  WriterOptions o;
  o.compression = c;
  o.chunk_size_bytes = 1500;
  McapWriter w(sink, o);
  const uint16_t s1 = w.AddSchema("dofc.recording.A", "protobuf", {1, 2, 3});
  const uint16_t s2 = w.AddSchema("dofc.recording.B", "protobuf", {4, 5});
  const uint16_t a = w.AddChannel("dofc/a", "protobuf", s1, {{"q", "reliable"}});
  const uint16_t b = w.AddChannel("dofc/b", "protobuf", s2);
  const uint16_t x = w.AddChannel("dofc/x", "cdr", 0);
  std::mt19937 rng(7);
  for (uint32_t i = 0; i < 400; ++i) {
    std::vector<uint8_t> payload(20 + rng() % 40);
    for (auto& v : payload) v = static_cast<uint8_t>(rng() % 7);  // compressible
    payload[0] = static_cast<uint8_t>(i);
    const uint16_t ch = i % 5 == 0 ? x : i % 2 ? a : b;
    w.Write(ch, i, 1000 + i, 900 + i, payload.data(), payload.size());
    if (i == 200) w.AddMetadata(Metadata{"note", {{"at", "200"}}});
  }
  const std::vector<uint8_t> att = {'c', 'a', 'l'};
  w.AddAttachment(1, 2, "calib.txt", "text/plain", att.data(), att.size());
  if (closed) {
    w.AddMetadata(Metadata{"dofc.recording", {{"summary", "{}"}}});
    w.Close();
  } else {
    w.FlushChunk();
  }
  return sink.bytes();
}

// Every record of a file from its prefixes: (offset, opcode, whole length).
std::vector<std::tuple<uint64_t, uint8_t, uint64_t>> Records(const std::vector<uint8_t>& f) {
  std::vector<std::tuple<uint64_t, uint8_t, uint64_t>> r;
  uint64_t pos = kMagicSize;
  while (pos + kRecordPrefixSize <= f.size()) {
    const uint64_t len = codec::U64At(f.data() + pos + 1);
    r.emplace_back(pos, f[pos], kRecordPrefixSize + len);
    if (f[pos] == static_cast<uint8_t>(Opcode::kFooter)) break;
    pos += kRecordPrefixSize + len;
  }
  return r;
}

// Every message of a file by (topic, sequence, payload).
std::multiset<Key> Messages(const std::vector<uint8_t>& bytes, const char* name) {
  const MemorySource src(bytes, name);
  ReaderOptions ro;
  ro.skip_bad_chunks = true;
  const McapReader r(src, ro);
  std::multiset<Key> out;
  r.ReadMessages([&](const MessageView& m, const Channel& c) {
    out.insert({c.topic, m.sequence, std::vector<uint8_t>(m.data, m.data + m.size)});
  });
  return out;
}

// Messages per chunk offset, from an intact file.
std::map<uint64_t, std::multiset<Key>> ChunkMessages(const std::vector<uint8_t>& bytes) {
  std::map<uint64_t, std::multiset<Key>> out;
  // Walk the chunks: a file holding only the header and one chunk each.
  const auto records = Records(bytes);
  const auto& header = records.at(0);
  for (const auto& [off, op, len] : records) {
    if (op != static_cast<uint8_t>(Opcode::kChunk)) continue;
    std::vector<uint8_t> f(
        bytes.begin(),
        bytes.begin() + static_cast<std::ptrdiff_t>(std::get<0>(header) + std::get<2>(header)));
    // Schemas and channels precede the first chunk: copy them too.
    for (const auto& [o2, op2, l2] : records) {
      if (op2 == static_cast<uint8_t>(Opcode::kSchema) ||
          op2 == static_cast<uint8_t>(Opcode::kChannel)) {
        if (o2 < off) f.insert(f.end(), bytes.begin() + o2, bytes.begin() + o2 + l2);
      }
    }
    f.insert(f.end(), bytes.begin() + off, bytes.begin() + off + len);
    out[off] = Messages(f, "one-chunk");
  }
  return out;
}

std::string Report(const RecoverResult& r) {
  std::string s;
  for (const auto& k : r.skipped) {
    s += "\n  skipped " + std::to_string(k.length) + " at " + std::to_string(k.offset) + " (" +
         k.kind + "): " + k.reason;
  }
  return s;
}

RecoverResult Recover(const std::vector<uint8_t>& in, std::vector<uint8_t>& out) {
  const MemorySource src(in, "in.mcap");
  MemorySink sink("out.mcap");
  RecoverResult r = RecoverMcap(src, sink);
  out = sink.bytes();
  return r;
}

TEST(Recover, TruncatedAtEveryRecordBoundaryKeepsEveryCompleteChunk) {
  const std::vector<uint8_t> full = Make(Compression::kZstd, /*closed=*/false);
  const auto chunks = ChunkMessages(full);
  ASSERT_GE(chunks.size(), 10u);
  for (const auto& [off, op, len] : Records(full)) {
    const uint64_t cut = off + len;
    std::vector<uint8_t> part(full.begin(), full.begin() + static_cast<std::ptrdiff_t>(cut));
    std::multiset<Key> expected;
    for (const auto& [c, msgs] : chunks) {
      if (c < cut) expected.insert(msgs.begin(), msgs.end());
    }
    std::vector<uint8_t> out;
    if (expected.empty()) {
      EXPECT_THAT([&] { Recover(part, out); },
                  ::testing::ThrowsMessage<RecordError>(HasSubstr("nothing to recover")))
          << "cut at " << cut;
      continue;
    }
    const RecoverResult r = Recover(part, out);
    EXPECT_TRUE(r.input_truncated) << cut;
    EXPECT_EQ(r.chunks_dropped, 0u) << cut;
    EXPECT_EQ(r.bytes_skipped, 0u) << cut;
    EXPECT_EQ(r.messages, expected.size()) << cut;
    const MemorySource rec(out, "out.mcap");
    const McapReader after(rec);
    EXPECT_TRUE(after.info().from_summary) << cut;
    EXPECT_EQ(Messages(out, "out.mcap"), expected) << cut;
  }
}

// Seeded single-byte flips in every record of the file (data section and summary): the output
// holds every message outside the flipped record and nothing that was not in the input.
class Flips : public ::testing::TestWithParam<Compression> {};

TEST_P(Flips, EveryRecordTypeKeepsEverythingOutsideTheDamage) {
  const std::vector<uint8_t> full = Make(GetParam());
  const std::multiset<Key> all = Messages(full, "full");
  const auto chunks = ChunkMessages(full);
  std::mt19937 rng(1234);
  std::map<uint8_t, int> flipped_types;
  for (const auto& [off, op, len] : Records(full)) {
    for (int k = 0; k < 6; ++k) {
      std::vector<uint8_t> bad = full;
      const uint64_t at = off + rng() % len;
      bad[at] ^= static_cast<uint8_t>(1 + rng() % 255);
      std::multiset<Key> must = all;
      const auto it = chunks.find(off);
      if (it != chunks.end()) {
        for (const Key& m : it->second) must.erase(must.find(m));
      }
      std::vector<uint8_t> out;
      RecoverResult r;
      try {
        r = Recover(bad, out);
      } catch (const RecordError& e) {
        ADD_FAILURE() << codec::OpcodeName(op) << " at " << off << ", byte " << at << ": "
                      << e.what();
        continue;
      }
      ++flipped_types[op];
      const std::multiset<Key> got = Messages(out, "out.mcap");
      EXPECT_EQ(r.messages, got.size());
      EXPECT_TRUE(std::includes(got.begin(), got.end(), must.begin(), must.end()))
          << codec::OpcodeName(op) << " at " << off << ", flipped byte " << at << ": " << got.size()
          << " of " << must.size() << " kept" << Report(r);
      EXPECT_TRUE(std::includes(all.begin(), all.end(), got.begin(), got.end()))
          << codec::OpcodeName(op) << ", flipped byte " << at << ": a message not in the input";
      if (it != chunks.end() && r.chunks_dropped == 1) {
        EXPECT_EQ(r.records_skipped, 1u) << at;
      }
    }
  }
  // Every record type of the file was hit.
  for (Opcode o : {Opcode::kHeader, Opcode::kSchema, Opcode::kChannel, Opcode::kChunk,
                   Opcode::kMessageIndex, Opcode::kMetadata, Opcode::kAttachment, Opcode::kDataEnd,
                   Opcode::kStatistics, Opcode::kChunkIndex, Opcode::kMetadataIndex,
                   Opcode::kAttachmentIndex, Opcode::kSummaryOffset}) {
    EXPECT_GT(flipped_types[static_cast<uint8_t>(o)], 0)
        << codec::OpcodeName(static_cast<uint8_t>(o));
  }
}

INSTANTIATE_TEST_SUITE_P(Compressions, Flips,
                         ::testing::Values(Compression::kZstd, Compression::kNone),
                         [](const auto& p) {
                           return std::string(p.param == Compression::kNone ? "none" : "zstd");
                         });

TEST(Recover, ACorruptedChunkLengthIsResynchronised) {
  const std::vector<uint8_t> full = Make(Compression::kZstd);
  const auto chunks = ChunkMessages(full);
  const std::multiset<Key> all = Messages(full, "full");
  std::mt19937_64 rng(99);
  int n = 0;
  for (const auto& [off, msgs] : chunks) {
    if (n++ % 4 != 1) continue;
    std::vector<uint8_t> bad = full;
    const uint64_t len = rng() % bad.size();  // anywhere: before or past the end
    std::memcpy(bad.data() + off + 1, &len, 8);
    std::vector<uint8_t> out;
    const RecoverResult r = Recover(bad, out);
    // Every other chunk is kept; the damaged one too when only its length was wrong and its
    // fields say where it ends (a longer length), else it is dropped.
    std::multiset<Key> must = all;
    for (const Key& m : msgs) must.erase(must.find(m));
    const std::multiset<Key> got = Messages(out, "out.mcap");
    EXPECT_TRUE(std::includes(got.begin(), got.end(), must.begin(), must.end()))
        << "chunk at " << off << " length " << len << ": " << got.size() << Report(r);
    EXPECT_TRUE(std::includes(all.begin(), all.end(), got.begin(), got.end())) << Report(r);
    EXPECT_EQ(r.chunks_dropped + r.lengths_repaired, 1u) << off << Report(r);
    EXPECT_EQ(got.size(), all.size() - r.chunks_dropped * msgs.size()) << Report(r);
  }
}

TEST(Recover, AHostileUncompressedSizeDropsThatChunkOnly) {
  const std::vector<uint8_t> full = Make(Compression::kZstd);
  const auto chunks = ChunkMessages(full);
  const auto& [off, msgs] = *std::next(chunks.begin(), 3);
  std::vector<uint8_t> bad = full;
  const uint64_t huge = uint64_t{1} << 34;
  std::memcpy(bad.data() + off + 9 + 16, &huge, 8);  // uncompressed_size
  std::vector<uint8_t> out;
  const RecoverResult r = Recover(bad, out);
  EXPECT_EQ(r.chunks_dropped, 1u);
  EXPECT_EQ(r.messages, Messages(full, "full").size() - msgs.size());
  ASSERT_EQ(r.skipped.size(), 1u);
  EXPECT_EQ(r.skipped[0].offset, off);
  EXPECT_THAT(r.skipped[0].reason, HasSubstr("17179869184 uncompressed bytes"));
}

constexpr int kRandomRounds = 200;

// Seeded random damage (several flipped bytes, a cut, or both): the reader either reads or
// throws RecordError (never anything else), and recover either throws RecordError or writes a
// complete file holding exactly the messages it reports, none of them invented.
TEST(Recover, RandomDamageIsReadOrRefusedAndRecoverNeverWritesAnEmptyFile) {
  const std::vector<uint8_t> full = Make(Compression::kZstd);
  std::mt19937_64 rng(20261217);
  for (int round = 0; round < kRandomRounds; ++round) {
    std::vector<uint8_t> bad = full;
    const int flips = 1 + static_cast<int>(rng() % 20);
    for (int k = 0; k < flips; ++k) bad[rng() % bad.size()] = static_cast<uint8_t>(rng());
    if (round % 3 == 0) bad.resize(8 + rng() % (bad.size() - 8));
    const MemorySource src(bad, "random.mcap");
    try {
      const McapReader r(src);
      r.ReadMessages([](const MessageView&, const Channel&) {});
    } catch (const RecordError&) {
    }
    std::vector<uint8_t> out;
    RecoverResult res;
    try {
      res = Recover(bad, out);
    } catch (const RecordError& e) {
      EXPECT_THAT(e.what(), HasSubstr("in.mcap: offset")) << round;
      continue;
    }
    const MemorySource rec(out, "out.mcap");
    const McapReader after(rec);
    EXPECT_TRUE(after.info().from_summary) << round;
    EXPECT_EQ(after.info().statistics.message_count, res.messages) << round;
    EXPECT_GT(res.messages + res.channels, 0u) << round;
  }
}

TEST(Recover, NothingToRecoverNamesTheOffset) {
  std::vector<uint8_t> head = Make(Compression::kZstd, false);
  head.resize(40);  // inside the first schema
  std::vector<uint8_t> out;
  EXPECT_THAT([&] { Recover(head, out); },
              ::testing::ThrowsMessage<RecordError>(
                  ::testing::AllOf(HasSubstr("in.mcap: offset"), HasSubstr("nothing to recover"))));
  const std::vector<uint8_t> text = {'h', 'e', 'l', 'l', 'o', ' ', 'w', 'o', 'r', 'l', 'd'};
  EXPECT_THAT([&] { Recover(text, out); },
              ::testing::ThrowsMessage<RecordError>(HasSubstr("not an MCAP file")));
}

}  // namespace
}  // namespace dofc::record
