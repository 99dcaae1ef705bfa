// The operator's files in deploy/systemd run a real deployment: every unit's ExecStart, with
// /etc/dofc/dofc.env's variables (here: loopback addresses, a fresh domain, security material
// of this test) and the unit instance (%i = station), started as a process the way systemd
// would, must bring up recorder, coordinator, pairs and plant, which fly the run to the end.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "process_runner.hpp"
#include "testbed_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using dofc::testing::Background;
using dofc::testing::RunDofc;
using nlohmann::json;

// The ExecStart of a unit file, continuation lines joined, split into words.
std::vector<std::string> ExecStart(const fs::path& unit) {
  std::ifstream f(unit);
  std::string line, cmd;
  bool in = false;
  while (std::getline(f, line)) {
    if (!in && line.rfind("ExecStart=", 0) != 0) continue;
    if (!in) line = line.substr(10);
    in = !line.empty() && line.back() == '\\';
    cmd += in ? line.substr(0, line.size() - 1) : line;
    if (!in) break;
  }
  std::vector<std::string> words;
  std::stringstream ss(cmd);
  for (std::string w; ss >> w;) words.push_back(w);
  return words;
}

// ${VAR} from `env`, %i from `instance`, the installed path of dofc from this build.
std::vector<std::string> Expand(std::vector<std::string> words,
                                const std::map<std::string, std::string>& env,
                                const std::string& instance) {
  for (auto& w : words) {
    for (const auto& [k, v] : env) {
      for (size_t at; (at = w.find("${" + k + "}")) != std::string::npos;) {
        w.replace(at, k.size() + 3, v);
      }
    }
    for (size_t at; (at = w.find("%i")) != std::string::npos;) w.replace(at, 2, instance);
  }
  EXPECT_EQ(words.front(), "/usr/local/bin/dofc");
  words.erase(words.begin());  // Background runs this build's dofc
  for (const auto& w : words) EXPECT_EQ(w.find("${"), std::string::npos) << "unexpanded " << w;
  return words;
}

class DeployTest : public dofc::testing::TestbedFixture {};

TEST_F(DeployTest, SystemdUnitsBringUpASecureDeploymentThatFliesTheRun) {
  const fs::path units = fs::path(DOFC_SOURCE_DIR) / "deploy" / "systemd";
  // The example environment file names every variable the units use.
  std::map<std::string, std::string> env;
  {
    std::ifstream f(units / "dofc.env.example");
    for (std::string line; std::getline(f, line);) {
      if (line.empty() || line[0] == '#') continue;
      const auto eq = line.find('=');
      ASSERT_NE(eq, std::string::npos) << line;
      env[line.substr(0, eq)] = line.substr(eq + 1);
    }
  }
  for (const char* k : {"DOFC_DOMAIN", "DOFC_PARTITION", "DOFC_ADDRESS", "DOFC_PEERS",
                        "DOFC_SCENARIO", "DOFC_OUT", "DOFC_RATE", "DOFC_DURATION", "DOFC_SECURE"}) {
    ASSERT_TRUE(env.count(k)) << k << " missing from dofc.env.example";
  }
  // This host: all nodes on loopback, a domain and partition of this test.
  std::mt19937 rng(static_cast<unsigned>(getpid()));
  env["DOFC_DOMAIN"] = std::to_string(1 + rng() % 200);
  env["DOFC_PARTITION"] = "deploy-" + std::to_string(getpid());
  env["DOFC_ADDRESS"] = "127.0.0.1";
  env["DOFC_PEERS"] = "127.0.0.1";
  env["DOFC_OUT"] = Dir("out");
  env["DOFC_RATE"] = "100";
  env["DOFC_DURATION"] = "3";
  env["DOFC_SECURE"] = Dir("sec");
  env["DOFC_SCENARIO"] = Dir("ex21.pbtxt");
  fs::create_directories(Dir("out"));
  std::ofstream(Dir("ex21.pbtxt")) << dofc::testing::kEx21Scenario;
  const auto init = RunDofc({"security", "init", Dir("sec"), "--stations", "2,9"});
  ASSERT_EQ(init.exit_code, 0) << init;

  // Started in the documented order: recorder and coordinator, the pairs, the plant last.
  std::vector<std::unique_ptr<Background>> nodes;
  auto start = [&](const std::string& unit, const std::string& instance, const std::string& log) {
    nodes.push_back(
        std::make_unique<Background>(Expand(ExecStart(units / unit), env, instance), Dir(log)));
  };
  start("dofc-recorder.service", "", "recorder.log");
  start("dofc-coordinator.service", "", "coordinator.log");
  start("dofc-sa@.service", "2", "sa-2.log");
  start("dofc-sa@.service", "9", "sa-9.log");
  start("dofc-plant.service", "", "plant.log");
  ASSERT_EQ(nodes.back()->Wait(std::chrono::seconds(120)), 0) << Dir("plant.log");
  for (size_t i = 0; i + 1 < nodes.size(); ++i) {
    if (i == 0) nodes[i]->Signal(SIGINT);  // the recorder runs until stopped (KillSignal)
    EXPECT_EQ(nodes[i]->Wait(std::chrono::seconds(30)), 0) << "node " << i;
  }
  const json plant = Read(dir_ / "out" / "plant.json");
  EXPECT_TRUE(plant["secure"].get<bool>());
  EXPECT_EQ(plant["steps"], 300);
  EXPECT_LT(plant["missing"].get<int>(), 30);  // realtime on a shared machine: a few may be late
  EXPECT_GE(plant["security"]["matched"].get<int>(), 4) << plant["security"];
  const auto t = Csv(dir_ / "out" / "trajectory.csv");
  ASSERT_EQ(t.size(), 301u);
  EXPECT_LT(t.back()[2], t.front()[2]);
  EXPECT_TRUE(fs::exists(dir_ / "out" / "recording.mcap"));
  const auto info = RunDofc({"bag", "info", Dir("out/recording.mcap"), "--json"});
  ASSERT_EQ(info.exit_code, 0) << info;
  EXPECT_THAT(info.out, ::testing::HasSubstr("dofc/plant_state"));
}

}  // namespace
