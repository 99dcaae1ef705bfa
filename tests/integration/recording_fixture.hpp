#pragma once
// The fixture of the recording integration tests: a private temporary directory per test (kept
// when the test fails), a scenario writer, CSV/JSON readers, waits with deadlines, and the
// Node.js check (tests/js/check_recording.js) run without a shell.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "process_runner.hpp"

namespace dofc::testing {

namespace fs = std::filesystem;
using nlohmann::json;
using ::testing::AllOf;
using ::testing::HasSubstr;

inline std::string SaJson(int station) { return "sa-" + std::to_string(station) + ".json"; }
inline std::string Indexed(const std::string& field, int i) {
  return field + "[" + std::to_string(i) + "]";
}

class RecordingTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/dofc-recording-XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }
  fs::path Dir(const std::string& name) const { return dir_ / name; }
  static json Read(const fs::path& p) { return json::parse(std::ifstream(p)); }
  // A scenario: thesis Example 2.1 with `extra` appended (e.g. a recording section).
  std::string Scenario(const std::string& extra, double duration_s, const char* mode = "LOCKSTEP") {
    const fs::path p = Dir("scenario.pbtxt");
    std::ofstream(p) << "name: \"ex21\"\n"
                     << "structure { chain { dof: 10 masses: [1] springs: [10] boundary: "
                        "FIXED_FIXED } modal_damping: 0.005 }\n"
                     << "pairs { stations: [2, 9] }\n"
                     << "design { added_damping: [0.05, 0.025] }\n"
                     << "initial { thesis_step: true }\n"
                     << "run { mode: " << mode << " rate_hz: 100 duration_s: " << duration_s
                     << " }\n"
                     << extra << "\n";
    return p.string();
  }
  static std::vector<std::vector<std::string>> Csv(const std::string& text) {
    std::vector<std::vector<std::string>> rows;
    std::stringstream ss(text);
    std::string line;
    while (std::getline(ss, line)) {
      std::vector<std::string> row;
      std::stringstream ls(line);
      std::string cell;
      while (std::getline(ls, cell, ',')) row.push_back(cell);
      if (!line.empty() && line.back() == ',') row.emplace_back();  // a trailing empty cell
      rows.push_back(row);
    }
    return rows;
  }
  static bool WaitFor(const std::function<bool()>& cond, std::chrono::seconds deadline) {
    const auto end = std::chrono::steady_clock::now() + deadline;
    while (std::chrono::steady_clock::now() < end) {
      if (cond()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return cond();
  }
  static std::string Slurp(const fs::path& p) {
    std::stringstream ss;
    ss << std::ifstream(p).rdbuf();
    return ss.str();
  }
  static RunResult Node(const std::vector<std::string>& args) {
    if (std::string(DOFC_NODE).empty()) {
      RunResult r;
      r.exit_code = 127;  // a failure, not a skip
      r.err = "node (Node.js) was not found at configure time; deploy/install-deps installs it";
      return r;
    }
    std::vector<std::string> a = {DOFC_SOURCE_DIR "/tests/js/check_recording.js"};
    a.insert(a.end(), args.begin(), args.end());
    return RunBinary(DOFC_NODE, a, std::chrono::seconds(120));
  }
  fs::path dir_;
};

// Columns of an exported CSV by name.
inline std::map<std::string, size_t> Columns(const std::vector<std::string>& header) {
  std::map<std::string, size_t> c;
  for (size_t i = 0; i < header.size(); ++i) c[header[i]] = i;
  return c;
}

}  // namespace dofc::testing
