#pragma once
// The shared fixture of the multi-process testbed tests: a private temporary directory per test
// (kept when the test fails, for the logs), JSON/CSV readers, trajectory comparison, and
// waits with deadlines.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "process_runner.hpp"

namespace dofc::testing {

/// Thesis Example 2.1 without `run` and `network` sections, for tests that add their own.
inline constexpr char kEx21Scenario[] =
    "name: \"ex21-test\"\n"
    "structure {\n"
    "  chain { dof: 10 masses: [1] springs: [10] boundary: FIXED_FIXED }\n"
    "  modal_damping: 0.005\n"
    "}\n"
    "pairs { stations: [2, 9] }\n"
    "design { added_damping: [0.05, 0.025] }\n"
    "initial { thesis_step: true }\n";

/// Three pairs (stations 2, 5, 9) on the Ex. 2.1 beam, for the degraded-mode tests (sa-5 lost
/// and back), without `run` and `network` sections.
inline constexpr char kThreePairScenario[] =
    "name: \"three\"\n"
    "structure {\n"
    "  chain { dof: 10 masses: [1] springs: [10] boundary: FIXED_FIXED }\n"
    "  modal_damping: 0.005\n"
    "}\n"
    "pairs { stations: [2, 5, 9] }\n"
    "design { added_damping: [0.05, 0.03, 0.02] }\n"
    "initial { thesis_step: true }\n";

class TestbedFixture : public ::testing::Test {
 protected:
  using json = nlohmann::json;
  void SetUp() override {
    char tmpl[] = "/tmp/dofc-testbed-XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override {
    if (!HasFailure()) std::filesystem::remove_all(dir_);
  }
  std::string Dir(const std::string& name) const { return (dir_ / name).string(); }
  static json Read(const std::filesystem::path& p) {
    std::ifstream f(p);
    return json::parse(f);
  }
  static std::vector<std::vector<double>> Csv(const std::filesystem::path& p) {
    std::ifstream f(p);
    std::string line;
    std::getline(f, line);
    std::vector<std::vector<double>> rows;
    while (std::getline(f, line)) {
      std::vector<double> row;
      std::stringstream ss(line);
      std::string cell;
      while (std::getline(ss, cell, ',')) row.push_back(std::stod(cell));
      rows.push_back(row);
    }
    return rows;
  }
  // Largest absolute difference between two trajectories of the same shape.
  static double MaxDifference(const std::vector<std::vector<double>>& a,
                              const std::vector<std::vector<double>>& b) {
    EXPECT_EQ(a.size(), b.size());
    double worst = 0.0;
    for (size_t k = 0; k < std::min(a.size(), b.size()); ++k) {
      EXPECT_EQ(a[k].size(), b[k].size()) << "row " << k;
      for (size_t j = 0; j < std::min(a[k].size(), b[k].size()); ++j) {
        worst = std::max(worst, std::abs(a[k][j] - b[k][j]));
      }
    }
    return worst;
  }
  // Waits until `file` contains `text` or the deadline passes.
  static bool WaitForText(const std::filesystem::path& file, const std::string& text,
                          std::chrono::seconds deadline) {
    const auto end = std::chrono::steady_clock::now() + deadline;
    while (std::chrono::steady_clock::now() < end) {
      std::ifstream f(file);
      std::stringstream ss;
      ss << f.rdbuf();
      if (ss.str().find(text) != std::string::npos) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
  }
  // Waits for the launcher's run.json (domain, partition) in `out`, at most 60 s.
  static json WaitForRun(const std::filesystem::path& out) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (std::chrono::steady_clock::now() < end) {
      if (std::filesystem::exists(out / "run.json")) {
        try {
          return Read(out / "run.json");
        } catch (const json::exception&) {
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ADD_FAILURE() << "no run.json in " << out;
    return json();
  }
  static std::vector<pid_t> NodePids(const std::filesystem::path& out) {
    std::vector<pid_t> pids;
    if (!std::filesystem::exists(out / "nodes.json")) return pids;
    for (const auto& n : Read(out / "nodes.json")) pids.push_back(n["pid"].get<pid_t>());
    return pids;
  }
  static void ExpectNoneAlive(const std::vector<pid_t>& pids) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    for (pid_t p : pids) {
      while (Alive(p) && std::chrono::steady_clock::now() < end) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      EXPECT_FALSE(Alive(p)) << "process " << p << " outlived the testbed";
    }
  }
  // The exit codes of every process of node `name` in report.json, in start order.
  static std::vector<int> ExitCodes(const json& report, const std::string& name) {
    std::vector<int> codes;
    for (const auto& n : report["nodes"]) {
      if (n["name"] == name) codes.push_back(n["exit_code"].get<int>());
    }
    return codes;
  }
  // The energy (trajectory.csv of `out`, 901 rows: 9 s at 100 Hz) decays through a pair's
  // failure at step `lost`, the survivors' epoch from `switched`, and after its return at `back`.
  static void ExpectDecaysThrough(const std::filesystem::path& out, int64_t lost, int64_t switched,
                                  int64_t back) {
    const auto t = Csv(out / "trajectory.csv");
    ASSERT_EQ(t.size(), 901u);
    const auto e = [&](int64_t k) { return t[static_cast<size_t>(k)][2]; };
    EXPECT_LT(e(switched + 100), e(lost));
    EXPECT_LT(e(back), e(switched));
    EXPECT_LT(e(900), e(back));
  }
  std::filesystem::path dir_;
};


}  // namespace dofc::testing
