// The recorder's file side closes a chunk by age even when no further message comes to close
// it, and hands it to the OS at once: while the recording is still open, another reader of the
// file (as after a SIGKILL) sees the message within the chunk window.
#include "recorder/recording_writer.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include "record/byte_io.hpp"
#include "record/mcap_reader.hpp"
#include "recorder/topic_codec.hpp"

namespace dofc::recorder {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// Messages readable in `path` now, by a linear scan of the open file.
uint64_t Readable(const std::string& path) {
  const record::FileSource src(path);
  const record::McapReader r(src);
  return r.info().statistics.message_count;
}

TEST(RecordingWriter, AnIdleChunkReachesTheFileWithinItsWindow) {
  char tmpl[] = "/tmp/dofc-recwriter-XXXXXX";
  ASSERT_NE(mkdtemp(tmpl), nullptr);
  const fs::path dir = tmpl;
  RecordingFileOptions o;
  o.path = (dir / "idle.mcap").string();
  o.mcap.chunk_duration_ns = 200'000'000;  // 200 ms
  RecordingWriter w(o, {FindTopic("dofc/plant_state")});
  std::vector<QueuedMessage> batch(1);
  batch[0].payload = "\x08\x01";
  batch[0].log_time_ns = 1'700'000'000'000'000'000;
  const auto pushed = Clock::now();
  w.Push(batch);
  // Not before it is due (the chunk is still open): checked when this thread got back within
  // 150 ms of the push (a loaded machine may resume it later, when the chunk may be due) ...
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const size_t early = Readable(o.path);
  const double early_ms = std::chrono::duration<double, std::milli>(Clock::now() - pushed).count();
  if (early_ms < 150.0) {
    EXPECT_EQ(early, 0u) << "readable after " << early_ms << " ms";
  }
  // ... and within the window plus scheduling slack after it.
  while (Readable(o.path) == 0 && Clock::now() - pushed < std::chrono::seconds(2)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const double after_ms = std::chrono::duration<double, std::milli>(Clock::now() - pushed).count();
  EXPECT_EQ(Readable(o.path), 1u);
  EXPECT_GE(after_ms, 150.0);
  EXPECT_LE(after_ms, 200.0 + 500.0);
  w.Finish(record::Metadata{"dofc.recording", {}});
  EXPECT_EQ(Readable(o.path), 1u);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace dofc::recorder
