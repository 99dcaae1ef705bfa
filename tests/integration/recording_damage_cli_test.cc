// `dofc bag` on damaged and hostile files, as a user runs it: a hostile length is exit 2 with
// its offset and no large allocation (the process runs under a 1 GiB address-space limit); a
// recover that salvages nothing exits 2 naming the offset and leaves no output file; one that
// salvages reports messages kept, chunks dropped and bytes skipped.
#include <cstring>

#include "record/byte_io.hpp"
#include "record/mcap_writer.hpp"
#include "recording_fixture.hpp"

namespace dofc::testing {
namespace {

constexpr rlim_t kOneGiB = rlim_t{1} << 30;

// 300 messages on one channel in ~15 zstd chunks; returns the chunk offsets via `chunks`.
std::vector<uint8_t> MakeFile(std::vector<uint64_t>& chunks) {
  record::MemorySink sink;
  record::WriterOptions o;
  o.chunk_size_bytes = 2048;
  record::McapWriter w(sink, o);
  // A dofc topic in cdr: bag export decodes it (the hostile chunk comes first).
  const uint16_t ch = w.AddChannel("dofc/plant_state", "cdr", 0);
  std::vector<uint8_t> payload(100, 3);
  uint64_t closed = 0;
  chunks.push_back(sink.Position());
  for (uint32_t i = 0; i < 300; ++i) {
    payload[0] = static_cast<uint8_t>(i);
    w.Write(ch, i, 1000 + i, 900 + i, payload.data(), payload.size());
    if (w.statistics().chunk_count != closed) {
      closed = w.statistics().chunk_count;
      chunks.push_back(sink.Position());  // the next chunk starts after this one's indexes
    }
  }
  w.Close();
  return sink.bytes();
}

void Write(const fs::path& p, const std::vector<uint8_t>& bytes) {
  std::ofstream(p, std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()),
             static_cast<std::streamsize>(bytes.size()));
}

TEST_F(RecordingTest, AHostileChunkSizeIsExit2WithItsOffsetAndRecoverDropsOnlyThatChunk) {
  std::vector<uint64_t> starts;
  std::vector<uint8_t> bytes = MakeFile(starts);
  // The first chunk starts where the first Message Index-free record after the channel is:
  // find the chunk opcodes from the offsets the writer reported.
  uint64_t chunk = 0;
  for (uint64_t s : starts) {
    if (s < bytes.size() && bytes[s] == 0x06) {
      chunk = s;
      break;
    }
  }
  ASSERT_GT(chunk, 0u);
  const uint64_t huge = uint64_t{1} << 34;  // 16 GiB
  std::memcpy(bytes.data() + chunk + 9 + 16, &huge, 8);
  const fs::path file = Dir("hostile.mcap");
  Write(file, bytes);
  // export reads the chunks: refused at the chunk's offset, nothing allocated beyond 1 GiB.
  const auto ex =
      RunBinary(DOFC_BINARY, {"bag", "export", file.string(), "--topic", "dofc/plant_state"},
                std::chrono::seconds(60), kOneGiB);
  EXPECT_EQ(ex.exit_code, 2) << ex;
  EXPECT_THAT(ex.err, AllOf(HasSubstr("offset " + std::to_string(chunk)),
                            HasSubstr("17179869184 uncompressed bytes"), HasSubstr("limit")));
  const fs::path out = Dir("fixed.mcap");
  const auto rv = RunBinary(DOFC_BINARY, {"bag", "recover", file.string(), "--out", out.string()},
                            std::chrono::seconds(60), kOneGiB);
  ASSERT_EQ(rv.exit_code, 0) << rv;
  EXPECT_THAT(rv.out, AllOf(HasSubstr("1 chunks dropped"), HasSubstr("skipped"),
                            HasSubstr("offset " + std::to_string(chunk))));
  const auto info = RunDofc({"bag", "info", out.string(), "--json"});
  ASSERT_EQ(info.exit_code, 0) << info;
  const json j = json::parse(info.out);
  EXPECT_GT(j["messages"].get<uint64_t>(), 250u);
  EXPECT_LT(j["messages"].get<uint64_t>(), 300u);
  EXPECT_FALSE(fs::exists(out.string() + ".partial"));
}

TEST_F(RecordingTest, ARecoverThatSalvagesNothingExits2AndLeavesNoOutput) {
  std::vector<uint64_t> starts;
  std::vector<uint8_t> bytes = MakeFile(starts);
  bytes.resize(starts.front() + 5);  // the header and channel, then 5 bytes of the first chunk
  const fs::path file = Dir("empty.mcap");
  Write(file, bytes);
  const fs::path out = Dir("empty-recovered.mcap");
  const auto rv = RunDofc({"bag", "recover", file.string(), "--out", out.string()});
  EXPECT_EQ(rv.exit_code, 2) << rv;
  EXPECT_THAT(rv.err, AllOf(HasSubstr(file.string() + ": offset " + std::to_string(starts.front())),
                            HasSubstr("nothing to recover")));
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(out.string() + ".partial"));
  // A text file is refused too, before any output exists.
  std::ofstream(Dir("notes.txt")) << "not a recording\n";
  const auto txt = RunDofc({"bag", "recover", Dir("notes.txt").string(), "--out", out.string()});
  EXPECT_EQ(txt.exit_code, 2) << txt;
  EXPECT_THAT(txt.err, HasSubstr("not an MCAP file"));
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(RecordingTest, AChunkWindowThatIsNotPositiveIsRefused) {
  const auto r = RunDofc({"record", "--chunk-ms", "0", "--out", Dir("x.mcap").string()});
  EXPECT_EQ(r.exit_code, 2) << r;
  EXPECT_THAT(r.err, HasSubstr("--chunk-ms 0: must be > 0"));
  EXPECT_FALSE(fs::exists(Dir("x.mcap")));
  const auto s = RunDofc({"testbed", "run", Scenario("recording { chunk_ms: -5 }", 1), "--out",
                          Dir("never").string()});
  EXPECT_EQ(s.exit_code, 2) << s;
  EXPECT_THAT(s.err, HasSubstr("recording.chunk_ms"));
  EXPECT_FALSE(fs::exists(Dir("never") / "nodes.json"));
}

}  // namespace
}  // namespace dofc::testing
