// Bounded disk: a recorder splitting by duration and one in snapshot mode, both fed by
// `dofc bag play` of a realtime testbed recording. The split files together hold exactly what
// was played (per topic); the snapshot written on SIGUSR1 holds only the last S seconds.
#include <random>

#include "recording_fixture.hpp"

namespace dofc::testing {
namespace {

TEST_F(RecordingTest, SplitByDurationAndSnapshotOnSignal) {
  const fs::path out = Dir("run");
  ASSERT_EQ(RunDofc({"testbed", "run", Scenario("", 3, "REALTIME"), "--out", out.string()},
                    std::chrono::seconds(240))
                .exit_code,
            0);
  std::random_device rd;
  const unsigned v = rd();
  const std::string domain = std::to_string(1 + v % 200);
  const std::string partition = "dofc-limits-" + std::to_string(getpid()) + "-" + std::to_string(v);
  Background split({"record", "--domain", domain, "--partition", partition, "--split-duration",
                    "1", "--out", Dir("split.mcap").string(), "--max-duration", "120"},
                   Dir("split.log").string());
  Background snap({"record", "--domain", domain, "--partition", partition, "--snapshot", "1",
                   "--out", Dir("snap.mcap").string(), "--max-duration", "120"},
                  Dir("snap.log").string());
  Background play({"bag", "play", (out / "recording.mcap").string(), "--domain", domain,
                   "--partition", partition, "--readers", "2", "--wait-readers", "60"},
                  Dir("play.log").string());
  // Once the splitter opened its third file, 2 s of the run have gone by: take a snapshot.
  ASSERT_TRUE(WaitFor([&] { return fs::exists(Dir("split_002.mcap")); }, std::chrono::seconds(90)))
      << Slurp(Dir("play.log")) << Slurp(Dir("split.log"));
  snap.Signal(SIGUSR1);
  ASSERT_EQ(play.Wait(std::chrono::seconds(60)), 0) << Slurp(Dir("play.log"));
  ASSERT_EQ(split.Wait(std::chrono::seconds(30)), 0) << Slurp(Dir("split.log"));
  ASSERT_EQ(snap.Wait(std::chrono::seconds(30)), 0) << Slurp(Dir("snap.log"));

  const std::string played_log = Slurp(Dir("play.log"));
  const size_t at = played_log.find("dofc bag play: ");
  ASSERT_NE(at, std::string::npos) << played_log;
  const uint64_t played = std::stoull(played_log.substr(at + 15));
  const json split_summary = Read(Dir("split.json"));
  uint64_t total = 0;
  ASSERT_GE(split_summary["files"].size(), 3u) << split_summary.dump(2);
  for (const auto& f : split_summary["files"]) {
    const auto info = RunDofc({"bag", "info", f.get<std::string>(), "--json"});
    ASSERT_EQ(info.exit_code, 0) << info;
    const json j = json::parse(info.out);
    EXPECT_TRUE(j["complete"].get<bool>()) << f;
    EXPECT_LE(j["duration_s"].get<double>(), 1.05) << f;
    total += j["messages"].get<uint64_t>();
  }
  // Per topic the split files hold what the source recording holds; dofc/status also has the
  // other recorder's own statuses (STARTING, READY, DONE: at most 3).
  const json source = json::parse(
      RunDofc({"bag", "info", (out / "recording.mcap").string(), "--json"}).out);
  EXPECT_EQ(source["messages"].get<uint64_t>(), played);
  for (const auto& c : source["channels"]) {
    const std::string topic = c["topic"];
    const uint64_t written = split_summary["topics"][topic]["written"];
    if (topic == "dofc/status") {
      EXPECT_GE(written, c["messages"].get<uint64_t>());
      EXPECT_LE(written, c["messages"].get<uint64_t>() + 3);
    } else {
      EXPECT_EQ(written, c["messages"].get<uint64_t>()) << topic;
    }
  }
  EXPECT_EQ(split_summary["totals"]["written"].get<uint64_t>(), total);
  EXPECT_EQ(split_summary["totals"]["lost_in_dds"], 0);
  EXPECT_EQ(split_summary["totals"]["dropped_by_recorder"], 0);

  // Snapshot mode wrote nothing but the snapshot: the last second before the signal.
  EXPECT_FALSE(fs::exists(Dir("snap.mcap")));
  const auto info = RunDofc({"bag", "info", Dir("snap-snapshot-0.mcap").string(), "--json"});
  ASSERT_EQ(info.exit_code, 0) << info << Slurp(Dir("snap.log"));
  const json j = json::parse(info.out);
  EXPECT_TRUE(j["complete"].get<bool>());
  EXPECT_GT(j["messages"].get<uint64_t>(), 100u);
  EXPECT_LT(j["messages"].get<uint64_t>(), played / 2);
  EXPECT_LE(j["duration_s"].get<double>(), 1.0 + 1e-9);
  EXPECT_GE(j["duration_s"].get<double>(), 0.5);
}

}  // namespace
}  // namespace dofc::testing
