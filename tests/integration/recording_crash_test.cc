// A recording survives the crash it was meant to capture: SIGKILL of the recorder, or of the
// launcher (its nodes die with it: PR_SET_PDEATHSIG), at a seeded random moment of a realtime
// Ex. 2.1 run leaves a file whose readable data reaches to within the chunk window of the kill
// (`--chunk-ms`, default 250 ms, plus the delivery slack below); the independent reader reads
// the same prefix, and `dofc bag recover` writes it complete.
#include <time.h>

#include <random>

#include "recording_fixture.hpp"

namespace dofc::testing {
namespace {

// The recorder's default chunk window, and what may come on top of it between a sample's
// publication and its chunk reaching the OS: DDS delivery, the recorder's 20 ms take loop, the
// writer thread, compression; generous because the test machine is shared and loaded.
constexpr int64_t kChunkMs = 250;
constexpr int64_t kSlackMs = 350;

int64_t NowRealtimeNs() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

class RecordingCrashTest : public RecordingTest {
 protected:
  // Starts a realtime run, waits for the first chunk on disk, then a seeded random delay;
  // returns the launcher (running) and the pids of its nodes.
  std::unique_ptr<Background> StartAndWait(const fs::path& out, unsigned seed) {
    auto launcher = std::make_unique<Background>(
        std::vector<std::string>{"testbed", "run", Scenario("", 8, "REALTIME"), "--out",
                                 out.string()},
        Dir("launcher.log").string());
    const fs::path file = out / "recording.mcap";
    const bool data = WaitFor(
        [&] {
          std::error_code ec;
          if (!fs::exists(file, ec)) return false;
          const auto info = RunDofc({"bag", "info", file.string(), "--json"});
          return info.exit_code == 0 && json::parse(info.out)["messages"].get<uint64_t>() > 0;
        },
        std::chrono::seconds(120));
    EXPECT_TRUE(data) << Slurp(Dir("launcher.log"));
    std::mt19937 rng(seed);
    const int delay_ms = 500 + static_cast<int>(rng() % 2500);
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    return launcher;
  }
  pid_t NodePid(const fs::path& out, const std::string& name) {
    for (const auto& n : Read(out / "nodes.json")) {
      if (n["name"] == name) return n["pid"].get<pid_t>();
    }
    return -1;
  }
  // The readable data of the killed recording reaches to within the window of the kill time;
  // the MCAP JS library reads the same prefix; recover writes it complete. Returns the count.
  uint64_t CheckWindow(const fs::path& file, int64_t kill_ns) {
    const auto info = RunDofc({"bag", "info", file.string(), "--json"});
    EXPECT_EQ(info.exit_code, 0) << info;
    const json ij = json::parse(info.out);
    EXPECT_TRUE(ij["truncated"].get<bool>()) << ij.dump(2);
    const int64_t first = ij["start_time_ns"].get<int64_t>();
    const int64_t last = ij["end_time_ns"].get<int64_t>();
    // The run (8 s of data) was still going at the kill, else the window says nothing.
    EXPECT_LT(kill_ns, first + 7500000000) << "killed after the run ended; the test is void";
    const double lost_ms = static_cast<double>(kill_ns - last) / 1e6;
    EXPECT_LE(lost_ms, kChunkMs + kSlackMs)
        << "the readable data ends " << lost_ms << " ms before the kill";
    EXPECT_GE(lost_ms, 0.0);
    std::cerr << "kill at " << static_cast<double>(kill_ns - first) / 1e9
              << " s into the recording: readable data ends " << lost_ms << " ms before it ("
              << ij["messages"] << " messages)\n";
    const uint64_t readable = ij["messages"];
    const RunResult js = Node({"--truncated", file.string()});
    EXPECT_EQ(js.exit_code, 0) << js;
    EXPECT_THAT(js.out, HasSubstr("\"messages\":" + std::to_string(readable)));
    const fs::path fixed = Dir("fixed.mcap");
    const auto rv = RunDofc({"bag", "recover", file.string(), "--out", fixed.string()});
    EXPECT_EQ(rv.exit_code, 0) << rv;
    EXPECT_THAT(rv.out, HasSubstr(std::to_string(readable) + " messages kept"));
    EXPECT_THAT(rv.out, HasSubstr("0 chunks dropped"));
    const auto info2 = RunDofc({"bag", "info", fixed.string(), "--json"});
    EXPECT_EQ(info2.exit_code, 0) << info2;
    const json fj = json::parse(info2.out);
    EXPECT_TRUE(fj["complete"].get<bool>());
    EXPECT_EQ(fj["read_via"], "summary");
    EXPECT_EQ(fj["messages"].get<uint64_t>(), readable);
    return readable;
  }
};

TEST_F(RecordingCrashTest, SigkillOfTheRecorderLosesAtMostTheChunkWindow) {
  const fs::path out = Dir("kill");
  auto launcher = StartAndWait(out, /*seed=*/20261217);
  const pid_t recorder = NodePid(out, "recorder");
  ASSERT_GT(recorder, 0);
  const int64_t kill_ns = NowRealtimeNs();
  ASSERT_EQ(kill(recorder, SIGKILL), 0);
  // No crash rule planned it: the run completes, its report is written, and the launcher
  // exits 1 naming the recorder.
  ASSERT_EQ(launcher->Wait(std::chrono::seconds(120)), 1) << Slurp(Dir("launcher.log"));
  EXPECT_THAT(Slurp(Dir("launcher.log")), HasSubstr("exited with 137 and no crash rule"));
  EXPECT_TRUE(Read(out / "report.json")["recording"].contains("error"));
  EXPECT_EQ(Read(out / "report.json")["unplanned_exits"][0]["name"], "recorder");
  EXPECT_GT(CheckWindow(out / "recording.mcap", kill_ns), 100u);
}

TEST_F(RecordingCrashTest, SigkillOfTheLauncherLosesAtMostTheChunkWindow) {
  const fs::path out = Dir("kill-launcher");
  auto launcher = StartAndWait(out, /*seed=*/4242);
  const pid_t recorder = NodePid(out, "recorder");
  ASSERT_GT(recorder, 0);
  std::vector<pid_t> nodes;
  for (const auto& n : Read(out / "nodes.json")) nodes.push_back(n["pid"].get<pid_t>());
  const int64_t kill_ns = NowRealtimeNs();
  launcher->Signal(SIGKILL);
  EXPECT_EQ(launcher->Wait(std::chrono::seconds(10)), 128 + SIGKILL);
  // Its nodes die with it (PR_SET_PDEATHSIG); none is left behind.
  EXPECT_TRUE(WaitFor(
      [&] {
        for (pid_t p : nodes) {
          if (Alive(p)) return false;
        }
        return true;
      },
      std::chrono::seconds(10)));
  for (pid_t p : nodes) {
    if (Alive(p)) kill(p, SIGKILL);  // clean up whatever the failure above left
  }
  EXPECT_GT(CheckWindow(out / "recording.mcap", kill_ns), 100u);
}

}  // namespace
}  // namespace dofc::testing
