// A NODE_FAILED status outside snapshot mode: the recorder used to take the snapshot path, which
// replaced the open recording by a snapshot file and closed it, so the next message was written
// through a null McapWriter (SIGSEGV) and recording.mcap kept 0 messages.
#include <random>

#include "recording_fixture.hpp"

namespace dofc::testing {
namespace {

TEST_F(RecordingTest, NodeFailedStatusKeepsTheRecordingWholeOutsideSnapshotMode) {
  const ScopedRunKey run_key;  // the nodes started here are one plain run
  std::random_device rd;
  const unsigned v = rd();
  const std::string domain = std::to_string(1 + v % 200);
  const std::string partition = "dofc-failed-" + std::to_string(getpid()) + "-" + std::to_string(v);
  const fs::path mcap = Dir("recording.mcap");
  Background recorder({"record", "--domain", domain, "--partition", partition, "--out",
                       mcap.string(), "--max-duration", "20"},
                      Dir("recorder.log").string());
  // A real plant that gives up waiting for its pairs: it publishes NODE_FAILED "start timeout"
  // (transient-local, so the recorder gets it even if it matches late) and exits.
  const RunResult plant = RunDofc({"plant", "--domain", domain, "--partition", partition,
                                   "--start-timeout", "3", "--out", Dir("plant").string()},
                                  std::chrono::seconds(60));
  EXPECT_NE(plant.exit_code, 0) << plant;
  EXPECT_THAT(plant.err, HasSubstr("not ready after 3 s")) << plant;
  // The plant's NODE_FAILED ends the recording (after the drain; --max-duration bounds it); no
  // signal.
  ASSERT_EQ(recorder.Wait(std::chrono::seconds(60)), 0) << Slurp(Dir("recorder.log"));
  EXPECT_FALSE(fs::exists(Dir("recording-snapshot-0.mcap"))) << "no snapshot outside snapshot mode";

  const RunResult info = RunDofc({"bag", "info", mcap.string(), "--json"});
  ASSERT_EQ(info.exit_code, 0) << info;
  const json j = json::parse(info.out);
  EXPECT_TRUE(j["complete"].get<bool>()) << j.dump(2);
  EXPECT_GT(j["messages"].get<uint64_t>(), 0u) << j.dump(2);
  const RunResult status = RunDofc({"bag", "export", mcap.string(), "--topic", "dofc/status"});
  ASSERT_EQ(status.exit_code, 0) << status;
  EXPECT_THAT(status.out, AllOf(HasSubstr("plant"), HasSubstr("start timeout"))) << status.out;
}

// Snapshot mode with dofc/status left out of --topics: the recorder still watches the statuses
// (its lifecycle), and a node's FAILED one still triggers the snapshot, as `dofc record` says.
// Before, only a recorded status did, so this run ended without one.
TEST_F(RecordingTest, NodeFailedStatusTriggersTheSnapshotWhenStatusIsNotRecorded) {
  const ScopedRunKey run_key;
  std::random_device rd;
  const unsigned v = rd();
  const std::string domain = std::to_string(1 + v % 200);
  const std::string partition =
      "dofc-snapfail-" + std::to_string(getpid()) + "-" + std::to_string(v);
  const fs::path mcap = Dir("recording.mcap");
  Background recorder(
      {"record", "--domain", domain, "--partition", partition, "--out", mcap.string(), "--snapshot",
       "5", "--topics", "dofc/sensor", "--max-duration", "20"},
      Dir("recorder.log").string());
  const RunResult plant = RunDofc({"plant", "--domain", domain, "--partition", partition,
                                   "--start-timeout", "3", "--out", Dir("plant").string()},
                                  std::chrono::seconds(60));
  EXPECT_NE(plant.exit_code, 0) << plant;
  ASSERT_EQ(recorder.Wait(std::chrono::seconds(60)), 0) << Slurp(Dir("recorder.log"));
  const fs::path snapshot = Dir("recording-snapshot-0.mcap");
  ASSERT_TRUE(fs::exists(snapshot)) << Slurp(Dir("recorder.log"));
  const RunResult info = RunDofc({"bag", "info", snapshot.string(), "--json"});
  ASSERT_EQ(info.exit_code, 0) << info;
  EXPECT_TRUE(json::parse(info.out)["complete"].get<bool>()) << info.out;
}

}  // namespace
}  // namespace dofc::testing
