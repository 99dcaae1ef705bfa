// Runs of hours (issue 20), shown on short real runs: every node's resident memory after N
// steps and after 4N steps (flat: trajectory rows streamed, statistics in streaming
// structures); `dofc report DIR` rebuilds the report of a run whose launcher was SIGKILLed and
// says what is known; a file-size limit (a full disk) stops the run cleanly with whole rows.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>

#include "process_runner.hpp"
#include "testbed_fixture.hpp"

namespace {

using dofc::testing::Background;
using dofc::testing::RunDofc;
using nlohmann::json;
using ::testing::HasSubstr;
using ::testing::StartsWith;
namespace fs = std::filesystem;

// A 20-DOF chain with two pairs, lockstep at 1 kHz (fast, deterministic); `tail` adds sections.
std::string Scenario(double duration_s, const std::string& tail) {
  return "name: \"long-run\"\n"
         "structure {\n"
         "  chain { dof: 20 masses: [1] springs: [10] boundary: FIXED_FIXED }\n"
         "  modal_damping: 0.005\n"
         "}\n"
         "pairs { stations: [3, 17] }\n"
         "design { added_damping: [0.05, 0.025] }\n"
         "initial { thesis_step: true }\n"
         "run { mode: LOCKSTEP rate_hz: 1000 duration_s: " +
         std::to_string(duration_s) + " }\n" + tail;
}

std::string Slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// VmRSS [kB] of a live process, -1 when it is gone.
int64_t RssKb(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(f, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stoll(line.substr(6));
  }
  return -1;
}

class LongRunTest : public dofc::testing::TestbedFixture {
 protected:
  std::string WriteScenario(const std::string& text) {
    const std::string path = Dir("scenario.pbtxt");
    std::ofstream(path) << text;
    return path;
  }
  // Waits until trajectory.csv in `out` holds at least `rows` rows (from its size and the
  // bytes a row of its first block takes), at most `deadline`.
  bool WaitForRows(const fs::path& out, int64_t rows, std::chrono::seconds deadline) {
    const fs::path csv = out / "trajectory.csv";
    const auto end = std::chrono::steady_clock::now() + deadline;
    while (std::chrono::steady_clock::now() < end) {
      std::error_code ec;
      const auto size = static_cast<int64_t>(fs::file_size(csv, ec));
      if (!ec && size > 0) {
        if (row_bytes_ == 0 && size > 64 * 1024) {
          std::ifstream f(csv);
          std::string line;
          std::getline(f, line);
          header_bytes_ = static_cast<int64_t>(line.size()) + 1;
          int64_t n = 0, bytes = 0;
          while (n < 64 && std::getline(f, line))
            bytes += static_cast<int64_t>(line.size()) + 1, ++n;
          row_bytes_ = n > 0 ? bytes / n : 0;
        }
        if (row_bytes_ > 0 && size >= header_bytes_ + rows * row_bytes_) return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }
  int64_t row_bytes_ = 0, header_bytes_ = 0;
};

// The memory check of issue 20 (not a timing one): RSS of every node process (plant, both
// pairs, coordinator, recorder, launcher) at N = 5000 steps and at 4N. Kept per-step rows would
// cost >= 45 doubles a step here (3 + 2 x 20 modes + 2 forces), 15000 x 360 B = 5.4 MB between
// the checkpoints. The recorder closes a chunk every 0.5 KiB and every millisecond (hundreds of
// times its default rate): each chunk's Chunk Index waits for the summary, ~320 B of heap a
// chunk while McapWriter kept them in memory (measured, two runs: recorder +2920 and +2692 kB
// between the checkpoints, 15762 and 14598 chunks in the recording), ~120 B of a temporary file
// now (+432 and +216 kB; 15367 and 9384 chunks). By time alone the count followed the run's
// speed (3494 chunks once the lockstep loop ran in the receive thread, 2026-12-23); the 0.5 KiB
// size bound makes it follow the bytes recorded (~17,000 chunks).
// The recording leaves out dofc/plant_state: its writer's history is a bounded 8192 samples by
// design (the recorder's allowed lag), whose filling and draining would hide a per-step growth
// of the plant.
TEST_F(LongRunTest, EveryNodesMemoryIsFlatWhileTheTrajectoryStreams) {
  const int64_t n = 5000;
  const std::string scenario = WriteScenario(
      Scenario(21.0,
               "recording { topics: [\"dofc/sensor\", \"dofc/measurement\", \"dofc/command\", "
               "\"dofc/gain\", \"dofc/status\"] chunk_ms: 1 chunk_kb: 0.5 }\n"));
  const fs::path out = dir_ / "run";
  Background launcher({"testbed", "run", scenario, "--out", out.string(), "--quiet"},
                      Dir("launcher.log"));
  WaitForRun(out);
  ASSERT_TRUE(WaitForRows(out, n, std::chrono::seconds(120))) << Slurp(dir_ / "launcher.log");
  std::map<std::string, pid_t> pids;
  for (const auto& node : Read(out / "nodes.json")) pids[node["name"]] = node["pid"].get<pid_t>();
  pids["launcher"] = launcher.pid();
  ASSERT_EQ(pids.size(), 6u) << Read(out / "nodes.json");  // recorder, coordinator, 2 sa, plant
  std::map<std::string, int64_t> at_n;
  for (const auto& [name, pid] : pids) at_n[name] = RssKb(pid);
  ASSERT_TRUE(WaitForRows(out, 4 * n, std::chrono::seconds(120))) << Slurp(dir_ / "launcher.log");
  std::map<std::string, int64_t> at_4n;
  for (const auto& [name, pid] : pids) at_4n[name] = RssKb(pid);
  ASSERT_EQ(launcher.Wait(std::chrono::seconds(120)), 0) << Slurp(dir_ / "launcher.log");
  constexpr int64_t kBoundKb = 1024;
  for (const auto& [name, kb] : at_n) {
    RecordProperty(name + "_rss_kb", std::to_string(kb) + " -> " + std::to_string(at_4n[name]));
    ASSERT_GT(kb, 0) << name << " was gone at step " << n;
    ASSERT_GT(at_4n[name], 0) << name << " was gone at step " << 4 * n;
    EXPECT_LT(at_4n[name] - kb, kBoundKb) << name << ": " << kb << " kB at step " << n << ", "
                                          << at_4n[name] << " kB at step " << 4 * n;
  }
  // The recording holds the chunks the check is about: enough that the old ~320 B of heap per
  // chunk, over the 3/4 of them closed between the checkpoints, would have grown past twice the
  // bound.
  const auto info = RunDofc({"bag", "info", (out / "recording.mcap").string(), "--json"});
  ASSERT_EQ(info.exit_code, 0) << info;
  const int64_t chunks = json::parse(info.out)["chunks"].get<int64_t>();
  RecordProperty("recording_chunks", std::to_string(chunks));
  EXPECT_GT(chunks * 320 * 3 / 4, 2 * kBoundKb * 1024) << info.out;
  const json report = Read(out / "report.json");
  EXPECT_EQ(report["trajectory"]["rows"], 21001);
  EXPECT_EQ(report["trajectory"]["status"], "ok");
  EXPECT_EQ(report["verdict"]["observed"], "decaying") << report["verdict"];
  // run.json said beforehand what the trajectory would take, within 10 %.
  const json expected = Read(out / "run.json")["expected_output"]["trajectory_csv"];
  const auto size = static_cast<double>(fs::file_size(out / "trajectory.csv"));
  EXPECT_NEAR(expected["expected_bytes"].get<double>(), size, 0.1 * size) << expected;
  EXPECT_GE(expected["upper_bound_bytes"].get<double>(), size) << expected;
}

// The launcher SIGKILLed mid-run takes its nodes with it (no plant.json); the streamed
// trajectory survives, and `dofc report DIR` rebuilds report.json / report.html from it with
// the verdict "interrupted" that claims nothing beyond the rows there. A finished run's
// rebuilt report agrees with the launcher's.
TEST_F(LongRunTest, ReportIsRebuiltFromTheRunDirectoryAfterTheLauncherWasKilled) {
  const std::string scenario = WriteScenario(Scenario(600.0, "recording { disabled: true }\n"));
  const fs::path out = dir_ / "killed";
  Background launcher({"testbed", "run", scenario, "--out", out.string(), "--quiet"},
                      Dir("launcher.log"));
  WaitForRun(out);
  ASSERT_TRUE(WaitForRows(out, 3000, std::chrono::seconds(120))) << Slurp(dir_ / "launcher.log");
  const std::vector<pid_t> nodes = NodePids(out);
  launcher.Signal(SIGKILL);
  ASSERT_EQ(launcher.Wait(std::chrono::seconds(30)), 128 + SIGKILL);
  ExpectNoneAlive(nodes);  // PR_SET_PDEATHSIG: they die with the launcher
  ASSERT_FALSE(fs::exists(out / "plant.json"));
  ASSERT_FALSE(fs::exists(out / "report.json"));

  const auto r = RunDofc({"report", out.string()}, std::chrono::seconds(120));
  EXPECT_EQ(r.exit_code, 1) << r;
  EXPECT_THAT(r.err, HasSubstr("dofc report: interrupted: the plant wrote no plant.json")) << r;
  const json report = Read(out / "report.json");
  // Whole rows in the file as the plant left it, and the report's row count is theirs.
  std::ifstream f(out / "trajectory.csv");
  std::string line;
  int64_t lines = 0;
  while (std::getline(f, line)) ++lines;
  const int64_t rows = report["trajectory"]["rows"].get<int64_t>();
  EXPECT_GE(rows, 3000);
  EXPECT_EQ(rows + 1 + report["trajectory"]["partial_rows"].get<int64_t>(), lines);
  EXPECT_EQ(report["verdict"]["observed"], "interrupted") << report["verdict"];
  EXPECT_THAT(report["verdict"]["reason"].get<std::string>(),
              StartsWith("the plant wrote no plant.json (killed, or still running): "
                         "trajectory.csv has " +
                         std::to_string(rows) + " whole rows"));
  EXPECT_TRUE(report["verdict"]["agrees"].is_null());
  EXPECT_TRUE(report["loop"]["steps"].is_null());
  EXPECT_TRUE(report["loop"]["latency_us"].is_null());
  EXPECT_EQ(report["rebuilt"]["launcher_report"], "absent");
  ASSERT_EQ(report["nodes"].size(), 4u);
  for (const auto& n : report["nodes"]) EXPECT_TRUE(n["exit_code"].is_null()) << n;
  const auto first = Csv(out / "trajectory.csv").front();
  EXPECT_EQ(report["energy"]["initial"].get<double>(), first[2]);
  EXPECT_THAT(Slurp(out / "report.html"), HasSubstr("id=\"fig-energy\""));

  // A finished run: the rebuilt report says what the launcher's said.
  const fs::path done = dir_ / "done";
  const std::string short_run = Dir("short.pbtxt");
  std::ofstream(short_run) << Scenario(2.0, "recording { disabled: true }\n");
  const auto run = RunDofc({"testbed", "run", short_run, "--out", done.string(), "--quiet"},
                           std::chrono::seconds(120));
  ASSERT_EQ(run.exit_code, 0) << run;
  const json original = Read(done / "report.json");
  fs::remove(done / "report.html");
  const auto again = RunDofc({"report", done.string(), "--quiet"}, std::chrono::seconds(120));
  ASSERT_EQ(again.exit_code, 0) << again;
  const json rebuilt = Read(done / "report.json");
  EXPECT_EQ(rebuilt["verdict"], original["verdict"]);
  EXPECT_EQ(rebuilt["modes"], original["modes"]);
  EXPECT_EQ(rebuilt["energy"], original["energy"]);
  EXPECT_EQ(rebuilt["nodes"], original["nodes"]);
  EXPECT_EQ(rebuilt["rebuilt"]["launcher_report"], "present");
  EXPECT_TRUE(fs::exists(done / "report.html"));

  // Not a run directory: the file that is missing and what writes it.
  const auto bad = RunDofc({"report", dir_.string()});
  EXPECT_EQ(bad.exit_code, 2) << bad;
  EXPECT_THAT(bad.err,
              HasSubstr((dir_ / "run.json").string() + ": not found: not a testbed run directory"));
}

// A full disk, for real: RLIMIT_FSIZE (prlimit) on the launcher and its nodes, which ignore
// SIGXFSZ, so write() fails with EFBIG when trajectory.csv reaches the limit. The plant stops the
// run, the file keeps whole rows only, and the verdict is "interrupted" for "disk full".
TEST_F(LongRunTest, AFullDiskStopsTheRunCleanlyWithWholeRows) {
  const std::string prlimit = "/usr/bin/prlimit";
  if (!fs::exists(prlimit)) GTEST_SKIP() << prlimit << " not installed (util-linux)";
  const int64_t limit = 1'000'000;  // trajectory.csv is ~6 MB; report.html ~0.3 MB fits
  const std::string scenario = WriteScenario(Scenario(6.0, "recording { disabled: true }\n"));
  const fs::path out = dir_ / "full";
  Background launcher(prlimit,
                      {"--fsize=" + std::to_string(limit), DOFC_BINARY, "testbed", "run", scenario,
                       "--out", out.string()},
                      Dir("launcher.log"));
  const int code = launcher.Wait(std::chrono::seconds(120));
  const std::string log = Slurp(dir_ / "launcher.log");
  ASSERT_EQ(code, 1) << log;
  EXPECT_THAT(log, HasSubstr("dofc testbed: interrupted: disk full: writing '"));
  EXPECT_THAT(log, HasSubstr("File too large"));
  const json plant = Read(out / "plant.json");
  EXPECT_EQ(plant["stop_reason"], "disk full");
  EXPECT_EQ(plant["trajectory"]["status"], "disk_full");
  const json report = Read(out / "report.json");
  EXPECT_EQ(report["verdict"]["observed"], "interrupted") << report["verdict"];
  EXPECT_THAT(report["verdict"]["reason"].get<std::string>(), StartsWith("disk full: writing"));
  EXPECT_TRUE(report["unplanned_exits"].empty()) << report["unplanned_exits"];
  // No corrupt file: within the limit, ends with a row's newline, every row whole.
  EXPECT_LE(static_cast<int64_t>(fs::file_size(out / "trajectory.csv")), limit);
  const std::string text = Slurp(out / "trajectory.csv");
  ASSERT_FALSE(text.empty());
  EXPECT_EQ(text.back(), '\n');
  const auto rows = Csv(out / "trajectory.csv");
  EXPECT_EQ(static_cast<int64_t>(rows.size()), plant["trajectory"]["rows"].get<int64_t>());
  EXPECT_EQ(report["trajectory"]["rows"], plant["trajectory"]["rows"]);
  EXPECT_EQ(report["trajectory"]["partial_rows"], 0);
  for (const auto& row : rows) ASSERT_EQ(row.size(), 45u);
  EXPECT_GT(rows.size(), 500u);
  EXPECT_LT(rows.size(), 6001u);
  EXPECT_TRUE(fs::exists(out / "report.html"));
}

}  // namespace
