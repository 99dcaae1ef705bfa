// End-to-end tests of the `dofc` binary: every bad input gives exit status 2, one line on stderr
// starting "dofc: error: " that says what, where and what to do, and nothing on stdout.
#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "process_runner.hpp"

namespace {

using dofc::testing::RunDofc;
using dofc::testing::RunResult;
using nlohmann::json;
using ::testing::ContainsRegex;
using ::testing::EndsWith;
using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;

// Bad input: status 2, stdout empty (nothing half-written), exactly one stderr line that starts
// with "dofc: error: " and contains every one of `parts`.
void ExpectBadInput(const RunResult& r, std::initializer_list<std::string> parts) {
  EXPECT_FALSE(r.timed_out) << r;
  EXPECT_EQ(r.exit_code, 2) << r;
  EXPECT_EQ(r.out, "") << "stdout must stay empty on error\n" << r;
  EXPECT_THAT(r.err, StartsWith("dofc: error: ")) << r;
  EXPECT_THAT(r.err, EndsWith("\n"));
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line on stderr\n" << r;
  for (const std::string& part : parts) EXPECT_THAT(r.err, HasSubstr(part));
}

// The location of a failure is the test line, not the helper's.
#define EXPECT_BAD_INPUT(result, ...)    \
  do {                                   \
    SCOPED_TRACE("bad input expected");  \
    ExpectBadInput(result, __VA_ARGS__); \
  } while (false)

std::string Scenario(const std::string& name) {
  return std::string(DOFC_SOURCE_DIR) + "/deploy/scenarios/" + name;
}

// ----------------------------------------------------------------------------------------------
// Fixture: one mkdtemp directory per test, so tests run in parallel under ctest -j.

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (std::filesystem::temp_directory_path() / "dofc_cli_XXXXXX").string();
    ASSERT_NE(mkdtemp(pattern.data()), nullptr) << "mkdtemp " << pattern;
    dir_ = pattern;
  }
  void TearDown() override {
    std::error_code ignored;
    std::filesystem::remove_all(dir_, ignored);
  }

  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  // Writes `text` to `name` in the test directory; returns its path.
  std::string Write(const std::string& name, const std::string& text) const {
    const std::string path = Path(name);
    std::ofstream out(path, std::ios::binary);
    out << text;
    EXPECT_TRUE(out.good()) << path;
    return path;
  }

  // Writes an n x n `coordinate real general` Matrix Market file with entries "row col value".
  std::string WriteMatrix(const std::string& name, int n,
                          std::initializer_list<const char*> entries) const {
    std::ostringstream text;
    text << "%%MatrixMarket matrix coordinate real general\n"
         << n << ' ' << n << ' ' << entries.size() << '\n';
    for (const char* e : entries) text << e << '\n';
    return Write(name, text.str());
  }

  std::string Identity3() const { return WriteMatrix("I3.mtx", 3, {"1 1 1", "2 2 1", "3 3 1"}); }
  // FIXED_FIXED chain of 3 unit springs.
  std::string Chain3() const {
    return WriteMatrix("K3.mtx", 3,
                       {"1 1 2", "2 2 2", "3 3 2", "2 1 -1", "1 2 -1", "3 2 -1", "2 3 -1"});
  }

  std::filesystem::path dir_;
};

// ----------------------------------------------------------------------------------------------
// Help and a successful design.

TEST_F(CliTest, HelpListsTheSubcommands) {
  const RunResult r = RunDofc({"--help"});
  EXPECT_EQ(r.exit_code, 0) << r;
  EXPECT_EQ(r.err, "");
  for (const char* sub : {"design", "place", "model"}) EXPECT_THAT(r.out, HasSubstr(sub));
}

TEST_F(CliTest, DesignHelpMentionsEveryFlag) {
  const RunResult r = RunDofc({"design", "--help"});
  EXPECT_EQ(r.exit_code, 0) << r;
  EXPECT_EQ(r.err, "");
  for (const char* flag :
       {"--mass", "--stiffness", "--damping", "--modal-damping", "--rayleigh", "--stations",
        "--place", "--criterion", "--added-damping", "--rate-diag", "--displacement-diag",
        "--residual-modes", "--json", "--chain", "--boundary", "--sparse"}) {
    EXPECT_THAT(r.out, HasSubstr(flag));
  }
  EXPECT_THAT(r.out, HasSubstr("Exit status: 0"));
}

TEST_F(CliTest, DesignExample21Json) {
  const RunResult r = RunDofc({"design", Scenario("ex21.pbtxt"), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r;
  EXPECT_EQ(r.err, "");
  const json j = json::parse(r.out);
  for (const char* key : {"stations", "frequencies", "rate_gain", "displacement_gain",
                          "closed_loop", "controllability", "location_index", "stable"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["stations"], json({2, 9}));
  EXPECT_EQ(j["stable"], true);

  // Ten unit masses, springs of 10, FIXED_FIXED: omega_j = 2 sqrt(10) sin(j pi / 22).
  const auto& w = j["frequencies"];
  ASSERT_EQ(w.size(), 10u);
  for (size_t i = 0; i < w.size(); ++i) {
    const double exact =
        2.0 * std::sqrt(10.0) * std::sin(static_cast<double>(i + 1) * std::numbers::pi / 22.0);
    EXPECT_NEAR(w[i].get<double>(), exact, 1e-9) << "mode " << i + 1;
    if (i > 0) {
      EXPECT_LT(w[i - 1].get<double>(), w[i].get<double>());
    }
  }
  for (const char* gain : {"rate_gain", "displacement_gain"}) {
    const auto& g = j[gain];
    ASSERT_EQ(g.size(), 2u) << gain;
    ASSERT_EQ(g[0].size(), 2u) << gain;
    ASSERT_EQ(g[1].size(), 2u) << gain;
    EXPECT_NEAR(g[0][1].get<double>(), g[1][0].get<double>(), 1e-12) << gain << " symmetric";
  }
  EXPECT_GT(j["rate_gain"][0][0].get<double>(), 0.0);
  EXPECT_EQ(j["displacement_gain"], json({{0.0, 0.0}, {0.0, 0.0}}));  // No Omega-bar: C2 = 0.

  const auto& poles = j["closed_loop"];
  ASSERT_EQ(poles.size(), 10u);
  double previous = -1.0;
  for (const auto& p : poles) {
    ASSERT_TRUE(p.contains("damping_ratio") && p.contains("frequency")) << p;
    EXPECT_GT(p["damping_ratio"].get<double>(), 0.0);
    EXPECT_GE(p["frequency"].get<double>(), previous) << "ascending by frequency";
    previous = p["frequency"].get<double>();
  }
  // Modes 1 and 2 get 5 % and 2.5 % on top of 0.5 % (thesis Table 2-1).
  EXPECT_NEAR(poles[0]["damping_ratio"].get<double>(), 0.055, 2e-3);
  EXPECT_NEAR(poles[1]["damping_ratio"].get<double>(), 0.030, 2e-3);
  EXPECT_EQ(j["controllability"].size(), 10u);
  EXPECT_NEAR(j["location_index"].get<double>(), 0.24, 5e-3);  // Thesis Ex. 3.1.
}

TEST_F(CliTest, DesignSvgWritesTheLocationRankingAndThePoleMap) {
  const RunResult r =
      RunDofc({"design", Scenario("ex21.pbtxt"), "--json", "--svg", Path("figs")});
  ASSERT_EQ(r.exit_code, 0) << r;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  std::ifstream loc_file(Path("figs/location.svg")), poles_file(Path("figs/poles.svg"));
  std::stringstream loc, poles;
  loc << loc_file.rdbuf();
  poles << poles_file.rdbuf();
  // One bar per station and series (chosen / other); the chosen ones carry their row minima.
  EXPECT_THAT(loc.str(), HasSubstr("id=\"fig-location\""));
  size_t bars = 0;
  for (size_t at = loc.str().find("class=\"bar\""); at != std::string::npos;
       at = loc.str().find("class=\"bar\"", at + 1)) {
    ++bars;
  }
  EXPECT_EQ(bars, 20u);
  EXPECT_THAT(loc.str(), Not(HasSubstr("data-category=\"2\" data-series=\"chosen\" "
                                       "data-value=\"0\"")));
  EXPECT_THAT(loc.str(), HasSubstr("data-category=\"3\" data-series=\"chosen\" data-value=\"0\""));
  // The pole map: as many closed-loop markers as oscillatory closed-loop poles in the JSON.
  EXPECT_THAT(poles.str(), HasSubstr("id=\"fig-poles\""));
  EXPECT_THAT(poles.str(), HasSubstr("data-name=\"closed loop\" data-points=\"10\""));
  EXPECT_THAT(poles.str(), HasSubstr("data-name=\"open loop\" data-points=\"10\""));
  EXPECT_EQ(j["closed_loop"].size(), 10u);  // ten modes, ten oscillatory pole pairs
}

TEST_F(CliTest, DesignTextReportGoesToStdout) {
  const RunResult r = RunDofc({"design", Scenario("ex21.pbtxt")});
  ASSERT_EQ(r.exit_code, 0) << r;
  EXPECT_EQ(r.err, "");
  EXPECT_THAT(r.out, HasSubstr("Stability certificate: STABLE"));
  EXPECT_THAT(r.out, HasSubstr("stations:  2, 9"));
}

// ----------------------------------------------------------------------------------------------
// Structures that fail validation.

TEST_F(CliTest, DimensionMismatch) {
  const std::string k4 = WriteMatrix("K4.mtx", 4, {"1 1 1", "2 2 1", "3 3 1", "4 4 1"});
  EXPECT_BAD_INPUT(RunDofc({"design", "--mass", Identity3(), "--stiffness", k4, "--stations", "1",
                            "--rate-diag", "0.1"}),
                   {"dimension mismatch", "K is 4x4 but M is 3x3", "K4.mtx", "same model"});
}

TEST_F(CliTest, NonSymmetricStiffnessNamesTheWorstEntry) {
  const std::string k = WriteMatrix(
      "K.mtx", 3, {"1 1 2", "2 2 2", "3 3 2", "2 1 -1", "1 2 -0.5", "3 2 -1", "2 3 -1"});
  EXPECT_BAD_INPUT(RunDofc({"design", "--mass", Identity3(), "--stiffness", k, "--stations", "1",
                            "--rate-diag", "0.1"}),
                   {"K is not symmetric", "K(2,1) = -1", "K(1,2) = -0.5", "symmetric"});
}

TEST_F(CliTest, MassWithZeroOrNegativeEntry) {
  for (const char* value : {"0", "-1"}) {
    SCOPED_TRACE(value);
    const std::string entry = std::string("2 2 ") + value;
    const std::string m = WriteMatrix("M.mtx", 3, {"1 1 1", entry.c_str(), "3 3 1"});
    EXPECT_BAD_INPUT(
        RunDofc({"design", "--mass", m, "--stiffness", Chain3(), "--stations", "1", "--rate-diag",
                 "0.1"}),
        {"M is not positive definite", std::string("M(2,2) = ") + value, "positive mass", "M.mtx"});
  }
}

TEST_F(CliTest, ConsistentMassIndefiniteWithPositiveDiagonal) {
  const std::string m = WriteMatrix("M.mtx", 2, {"1 1 1", "2 2 1", "1 2 2", "2 1 2"});
  const std::string k = WriteMatrix("K.mtx", 2, {"1 1 1", "2 2 1"});
  EXPECT_BAD_INPUT(
      RunDofc({"design", "--mass", m, "--stiffness", k, "--stations", "1", "--rate-diag", "0.1"}),
      {"M is not positive definite", "smallest eigenvalue -1", "off-diagonal"});
}

TEST_F(CliTest, StiffnessNotPositiveSemidefinite) {
  const std::string m = WriteMatrix("M.mtx", 2, {"1 1 1", "2 2 1"});
  const std::string k = WriteMatrix("K.mtx", 2, {"1 1 1", "2 2 1", "1 2 2", "2 1 2"});
  EXPECT_BAD_INPUT(
      RunDofc({"design", "--mass", m, "--stiffness", k, "--stations", "1", "--rate-diag", "0.1"}),
      {"K is not positive semidefinite", "smallest eigenvalue -1", "K.mtx"});
}

TEST_F(CliTest, DampingNotPositiveSemidefinite) {
  const std::string m = WriteMatrix("M.mtx", 2, {"1 1 1", "2 2 1"});
  const std::string d = WriteMatrix("D.mtx", 2, {"1 1 1", "2 2 1", "1 2 2", "2 1 2"});
  EXPECT_BAD_INPUT(RunDofc({"design", "--mass", m, "--stiffness", m, "--damping", d, "--stations",
                            "1", "--rate-diag", "0.1"}),
                   {"D is not positive semidefinite", "smallest eigenvalue -1", "--damping"});
}

TEST_F(CliTest, NanInAFileNamesTheLine) {
  const std::string k = Write("K.mtx",
                              "%%MatrixMarket matrix coordinate real general\n"  // 1
                              "% exported\n"                                     // 2
                              "3 3 3\n"                                          // 3
                              "1 1 2\n"                                          // 4
                              "2 2 nan\n"                                        // 5
                              "3 3 2\n");                                        // 6
  EXPECT_BAD_INPUT(RunDofc({"design", "--mass", Identity3(), "--stiffness", k, "--stations", "1",
                            "--rate-diag", "0.1"}),
                   {k + ":5:", "'nan' is not finite"});
}

TEST_F(CliTest, UnsupportedMatrixMarketHeaders) {
  struct Case {
    const char* word;
    const char* text;
  };
  for (const Case& c : {
           Case{"array",
                "%%MatrixMarket matrix array real general\n3 3\n1\n0\n0\n0\n1\n0\n0\n0\n1\n"},
           Case{"complex", "%%MatrixMarket matrix coordinate complex general\n3 3 1\n1 1 1 0\n"},
           Case{"pattern", "%%MatrixMarket matrix coordinate pattern general\n3 3 1\n1 1\n"},
       }) {
    SCOPED_TRACE(c.word);
    const std::string k = Write(std::string(c.word) + ".mtx", c.text);
    EXPECT_BAD_INPUT(RunDofc({"design", "--mass", Identity3(), "--stiffness", k, "--stations", "1",
                              "--rate-diag", "0.1"}),
                     {k + ":1:", std::string("'") + c.word + "'", "unsupported",
                      "supported: 'coordinate real|integer general|symmetric'"});
  }
}

TEST_F(CliTest, MissingMatrixFile) {
  EXPECT_BAD_INPUT(RunDofc({"design", "--mass", Identity3(), "--stiffness", Path("none.mtx"),
                            "--stations", "1", "--rate-diag", "0.1"}),
                   {"cannot open '" + Path("none.mtx") + "'", "No such file"});
}

TEST_F(CliTest, MassWithoutStiffness) {
  EXPECT_BAD_INPUT(
      RunDofc({"design", "--mass", Identity3(), "--stations", "1", "--rate-diag", "0.1"}),
      {"--mass and --stiffness go together", "give both"});
}

// ----------------------------------------------------------------------------------------------
// Pairs and targets.

TEST_F(CliTest, StationOutOfRange) {
  EXPECT_BAD_INPUT(RunDofc({"design", "--mass", Identity3(), "--stiffness", Chain3(), "--stations",
                            "0,3", "--rate-diag", "0.1,0.1"}),
                   {"--stations[1] = 0 is out of range 1..3", "1-based"});
  EXPECT_BAD_INPUT(RunDofc({"design", "--mass", Identity3(), "--stiffness", Chain3(), "--stations",
                            "4", "--rate-diag", "0.1"}),
                   {"--stations[1] = 4 is out of range 1..3"});
}

TEST_F(CliTest, RepeatedStation) {
  EXPECT_BAD_INPUT(RunDofc({"design", "--mass", Identity3(), "--stiffness", Chain3(), "--stations",
                            "2,2", "--rate-diag", "0.1,0.1"}),
                   {"--stations[2] = 2 is repeated", "one S/A pair"});
}

TEST_F(CliTest, MorePairsThanDof) {
  EXPECT_BAD_INPUT(RunDofc({"design", "--mass", Identity3(), "--stiffness", Chain3(), "--place",
                            "5", "--rate-diag", "0.1,0.1,0.1,0.1,0.1"}),
                   {"--place 5", "3 DOF", "at most 3"});
  EXPECT_BAD_INPUT(
      RunDofc({"place", "--mass", Identity3(), "--stiffness", Chain3(), "--place", "5"}),
      {"--place 5", "3 DOF"});
}

// No chain can give a singular Theta_I: the first n modes of a Jacobi (chain) matrix are a
// Chebyshev system, so any n distinct stations see them independently. Three uncoupled
// oscillators (M = I, K = diag(1, 4, 9)) have mode 2 = e2, which stations {1, 3} cannot see.
TEST_F(CliTest, SingularThetaSaysWhichModeIsNotSeen) {
  const std::string k = WriteMatrix("K.mtx", 3, {"1 1 1", "2 2 4", "3 3 9"});
  EXPECT_BAD_INPUT(RunDofc({"design", "--mass", Identity3(), "--stiffness", k, "--stations", "1,3",
                            "--rate-diag", "0.1,0.1"}),
                   {"Theta_I", "singular", "stations {1,3} cannot see mode 2", "--place 2"});
  // The placement criterion avoids it (structural damping: mode 3 is seen by no pair).
  const RunResult placed =
      RunDofc({"design", "--mass", Identity3(), "--stiffness", k, "--place", "2", "--criterion",
               "conditioning", "--rate-diag", "0.1,0.1", "--modal-damping", "0.01", "--json"});
  ASSERT_EQ(placed.exit_code, 0) << placed;
  EXPECT_EQ(json::parse(placed.out)["stations"], json({1, 2}));
}

TEST_F(CliTest, AddedDampingWithWrongCount) {
  EXPECT_BAD_INPUT(RunDofc({"design", "--mass", Identity3(), "--stiffness", Chain3(), "--stations",
                            "1,3", "--added-damping", "0.1"}),
                   {"--added-damping has 1 values but there are 2 S/A pairs", "--stations 1,3",
                    "one value per pair"});
}

TEST_F(CliTest, ScenarioTargetsDoNotMatchStationsFromFlags) {
  EXPECT_BAD_INPUT(RunDofc({"design", Scenario("ex21.pbtxt"), "--stations", "1,5,9"}),
                   {"design.added_damping in", "ex21.pbtxt", "3 S/A pairs", "--stations 1,5,9"});
}

TEST_F(CliTest, AddedDampingOnARigidBodyModeSuggestsRateDiag) {
  EXPECT_BAD_INPUT(RunDofc({"design", "--chain", "5", "--boundary", "FREE_FREE", "--chain-springs",
                            "10", "--stations", "1,5", "--added-damping", "0.05,0.05"}),
                   {"rigid-body mode", "omega_1 = 0", "--rate-diag"});
}

TEST_F(CliTest, NoTargets) {
  EXPECT_BAD_INPUT(
      RunDofc({"design", "--mass", Identity3(), "--stiffness", Chain3(), "--stations", "1"}),
      {"--added-damping", "--rate-diag"});
}

TEST_F(CliTest, ModalDampingAndRayleighExcludeEachOther) {
  EXPECT_BAD_INPUT(RunDofc({"design", Scenario("ex21.pbtxt"), "--modal-damping", "0.01",
                            "--rayleigh", "0.1,0.01"}),
                   {"--modal-damping and --rayleigh exclude each other"});
}

TEST_F(CliTest, ScenarioAndFilesTogether) {
  EXPECT_BAD_INPUT(
      RunDofc({"design", Scenario("ex21.pbtxt"), "--mass", Identity3(), "--stiffness", Chain3()}),
      {"give a scenario or --mass/--stiffness/--chain, not both"});
}

TEST_F(CliTest, ChainSpringsWrongCountNamesTheFlags) {
  EXPECT_BAD_INPUT(RunDofc({"design", "--chain", "10", "--boundary", "FIXED_FIXED",
                            "--chain-springs", "1,2,3", "--stations", "1", "--rate-diag", "1"}),
                   {"--chain-springs", "got 3 springs", "11", "10 masses FIXED_FIXED"});
}

// ----------------------------------------------------------------------------------------------
// Scenario files and usage errors.

TEST_F(CliTest, ScenarioErrorNamesFileAndLine) {
  const std::string s = Write("bad.pbtxt",
                              "name: \"bad\"\n"  // 1
                              "structure {\n"    // 2
                              "  chain { dof: 10 masses: [1] springs: [10] "
                              "boundary: FIXED_FIXED }\n"                    // 3
                              "}\n"                                          // 4
                              "pairs {\n"                                    // 5
                              "  stations: [\n"                              // 6
                              "    2,\n"                                     // 7
                              "    11\n"                                     // 8
                              "  ]\n"                                        // 9
                              "}\n"                                          // 10
                              "design { added_damping: [0.05, 0.025] }\n");  // 11
  EXPECT_BAD_INPUT(RunDofc({"design", s}),
                   {s + ":8: pairs.stations[2] = 11 is out of range 1..10"});
}

TEST_F(CliTest, ScenarioSyntaxError) {
  const std::string s = Write("syntax.pbtxt", "name: \"x\"\npairs { stations: [2, 9 }\n");
  EXPECT_BAD_INPUT(RunDofc({"design", s}), {s + ":2:25:", "idl/scenario.proto"});
}

TEST_F(CliTest, ScenarioMatrixFilesAreRelativeToTheScenario) {
  const RunResult model = RunDofc(
      {"model", "chain", "--chain", "4", "--boundary", "FIXED_FREE", "--out", Path("mats")});
  ASSERT_EQ(model.exit_code, 0) << model;
  const std::string s = Write("files.pbtxt",
                              "structure {\n"
                              "  matrix_market { mass: \"mats/M.mtx\" stiffness: \"mats/K.mtx\" }\n"
                              "  modal_damping: 0.01\n"
                              "}\n"
                              "pairs { stations: [4] }\n"
                              "design { added_damping: [0.05] }\n");
  const RunResult r = RunDofc({"design", s, "--json"});  // Run from the build directory.
  ASSERT_EQ(r.exit_code, 0) << r;
  EXPECT_EQ(json::parse(r.out)["structure"]["dof"], 4);
  // A missing file names the scenario entry and the resolved path.
  const std::string missing =
      Write("missing.pbtxt",
            "structure {\n"
            "  matrix_market { mass: \"mats/M.mtx\" stiffness: \"K.mtx\" }\n"
            "}\n"
            "pairs { stations: [1] }\n"
            "design { rate_diag: [1] }\n");
  EXPECT_BAD_INPUT(RunDofc({"design", missing}), {missing + ":2: structure.matrix_market.stiffness",
                                                  Path("K.mtx"), "does not exist"});
}

TEST_F(CliTest, MissingScenarioFile) {
  EXPECT_BAD_INPUT(RunDofc({"design", Path("none.pbtxt")}),
                   {"File does not exist", Path("none.pbtxt"), "dofc design --help"});
}

TEST_F(CliTest, UnknownFlag) {
  EXPECT_BAD_INPUT(RunDofc({"design", Scenario("ex21.pbtxt"), "--bogus"}),
                   {"--bogus", "not expected", "dofc design --help"});
  EXPECT_BAD_INPUT(RunDofc({"--bogus"}), {"subcommand is required", "not understood: --bogus"});
  EXPECT_BAD_INPUT(RunDofc({"desing", "ex21.pbtxt"}), {"not understood: desing ex21.pbtxt"});
}

TEST_F(CliTest, BadFlagValue) {
  EXPECT_BAD_INPUT(RunDofc({"design", Scenario("ex21.pbtxt"), "--stations", "a,b"}),
                   {"--stations", "a,b"});
  EXPECT_BAD_INPUT(RunDofc({"design", "--chain", "3", "--boundary", "FIXED"}),
                   {"--boundary", "FIXED"});
}

TEST_F(CliTest, NoSubcommand) {
  EXPECT_BAD_INPUT(RunDofc({}), {"subcommand is required", "dofc --help"});
  EXPECT_BAD_INPUT(RunDofc({"model"}), {"subcommand is required", "dofc model --help"});
}

TEST_F(CliTest, NoStructure) {
  EXPECT_BAD_INPUT(RunDofc({"design", "--stations", "1", "--rate-diag", "1"}),
                   {"no structure", "--mass M.mtx --stiffness K.mtx", "--chain N"});
}

// ----------------------------------------------------------------------------------------------
// Certificate failure: status 3, the report on stdout, one line of reason on stderr.

TEST_F(CliTest, UndampedSparseChainIsNotCertified) {
  // No structural damping and rank-2 feedback: D + B1 is singular on the modes the sparse
  // solver did not compute, so Theorem 2.1 cannot hold and no full eigenvalue test can decide.
  const RunResult r =
      RunDofc({"design", "--chain", "300", "--boundary", "FREE_FREE", "--stations", "1,300",
               "--rate-diag", "0.1,0.1", "--displacement-diag", "0.25,0.25", "--sparse", "--json"});
  ASSERT_FALSE(r.timed_out);
  EXPECT_EQ(r.exit_code, 3) << r;
  const json j = json::parse(r.out);  // Complete JSON despite the failure.
  EXPECT_EQ(j["stable"], false);
  EXPECT_EQ(j["certificate"]["theorem_2_1"], false);
  EXPECT_EQ(j["stations"], json({1, 300}));
  EXPECT_THAT(r.err, StartsWith("dofc: not certified: "));
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r;
  EXPECT_THAT(r.err, HasSubstr("D + B1 > 0 fails"));
  EXPECT_THAT(r.err, HasSubstr("--modal-damping"));
  EXPECT_THAT(r.err, HasSubstr("drop --sparse"));

  const RunResult text =
      RunDofc({"design", "--chain", "300", "--boundary", "FREE_FREE", "--stations", "1,300",
               "--rate-diag", "0.1,0.1", "--displacement-diag", "0.25,0.25", "--sparse"});
  EXPECT_EQ(text.exit_code, 3) << text;
  EXPECT_THAT(text.out, HasSubstr("Stability certificate: NOT CERTIFIED"));
  EXPECT_THAT(text.err, HasSubstr("D + B1 > 0 fails"));
}

TEST_F(CliTest, UndampedModeNoPairSeesIsNotCertified) {
  // Uncoupled oscillators without damping: pairs at 1 and 2 leave mode 3 undamped. Every mode is
  // in the model, so the closed-loop eigenvalues decide, and they have Re(lambda) = 0.
  const std::string k = WriteMatrix("K.mtx", 3, {"1 1 1", "2 2 4", "3 3 9"});
  const RunResult r = RunDofc({"design", "--mass", Identity3(), "--stiffness", k, "--stations",
                               "1,2", "--rate-diag", "0.1,0.1", "--json"});
  EXPECT_EQ(r.exit_code, 3) << r;
  EXPECT_EQ(json::parse(r.out)["stable"], false);
  EXPECT_THAT(r.err, StartsWith("dofc: not certified: "));
  EXPECT_THAT(r.err, HasSubstr("max Re(lambda) = 0"));
  EXPECT_THAT(r.err, HasSubstr("every mode is damped"));
  EXPECT_THAT(r.err, Not(HasSubstr("--sparse")));
}

// ----------------------------------------------------------------------------------------------
// Placement (thesis Ex. 3.2) and generated models.

const std::vector<std::string> kExample32 = {"place",
                                             "--chain",
                                             "10",
                                             "--chain-springs",
                                             "10",
                                             "--boundary",
                                             "FIXED_FREE",
                                             "--chain-masses",
                                             "2.0,1.9,1.8,1.7,1.6,1.5,1.4,1.3,1.2,1.1",
                                             "--place",
                                             "2"};

TEST_F(CliTest, PlaceExample32Text) {
  const RunResult r = RunDofc(kExample32);
  ASSERT_EQ(r.exit_code, 0) << r;
  EXPECT_EQ(r.err, "");
  EXPECT_THAT(r.out, ContainsRegex("thesis +\\{5,10\\} +0\\.29"));
  EXPECT_THAT(r.out, ContainsRegex("1 +10 +0\\.21"));  // Rank 1: station 10.
  EXPECT_THAT(r.out, ContainsRegex("2 +5 +0\\.08"));   // Rank 2: station 5.
}

TEST_F(CliTest, PlaceExample32Json) {
  std::vector<std::string> args = kExample32;
  args.push_back("--json");
  const RunResult r = RunDofc(args);
  ASSERT_EQ(r.exit_code, 0) << r;
  const json j = json::parse(r.out);
  ASSERT_GE(j["placements"].size(), 1u);
  const auto& thesis = j["placements"][0];
  EXPECT_EQ(thesis["criterion"], "thesis");
  EXPECT_EQ(thesis["stations"], json({5, 10}));
  EXPECT_NEAR(thesis["location_index"].get<double>(), 0.294, 5e-4);
  EXPECT_EQ(j["thesis_ranking"][0]["station"], 10);
  EXPECT_EQ(j["thesis_ranking"][1]["station"], 5);
  EXPECT_EQ(j["complete"], true);
}

TEST_F(CliTest, PlaceNeedsACount) {
  EXPECT_BAD_INPUT(RunDofc({"place", "--chain", "5", "--boundary", "FIXED_FIXED"}), {"--place N"});
}

TEST_F(CliTest, ModelChainFilesAreAcceptedByDesign) {
  const std::string out = Path("chain50");
  const RunResult model =
      RunDofc({"model", "chain", "--chain", "50", "--boundary", "FIXED_FIXED", "--out", out});
  ASSERT_EQ(model.exit_code, 0) << model;
  EXPECT_EQ(model.err, "");
  EXPECT_THAT(model.out, HasSubstr("50 DOF, FIXED_FIXED"));
  ASSERT_TRUE(std::filesystem::exists(out + "/M.mtx"));
  ASSERT_TRUE(std::filesystem::exists(out + "/K.mtx"));

  const RunResult r =
      RunDofc({"design", "--mass", out + "/M.mtx", "--stiffness", out + "/K.mtx", "--modal-damping",
               "0.005", "--stations", "10,40", "--added-damping", "0.05,0.02", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r;
  EXPECT_EQ(r.err, "");
  const json j = json::parse(r.out);
  EXPECT_EQ(j["structure"]["dof"], 50);
  EXPECT_EQ(j["stable"], true);
  // Unit masses and springs: omega_1 = 2 sin(pi / 102).
  EXPECT_NEAR(j["frequencies"][0].get<double>(), 2.0 * std::sin(std::numbers::pi / 102.0), 1e-9);
}

TEST_F(CliTest, HundredThousandDofMatrixMarketChainWithEightPairs) {
  // Issue acceptance: a 100,000-DOF sparse chain exported as Matrix Market, 8 pairs placed by the
  // criterion; the first 8 frequencies against the closed form 2 sqrt(k/m) sin(j pi / (2(N+1))).
  const std::string out = Path("chain1e5");
  const RunResult model = RunDofc({"model", "chain", "--chain", "100000", "--chain-springs",
                                   "10", "--boundary", "FIXED_FIXED", "--out", out});
  ASSERT_EQ(model.exit_code, 0) << model;
  const RunResult r = RunDofc(
      {"design", "--mass", out + "/M.mtx", "--stiffness", out + "/K.mtx", "--modal-damping",
       "0.005", "--place", "8", "--added-damping", "0.05,0.05,0.05,0.05,0.05,0.05,0.05,0.05",
       "--json"},
      std::chrono::seconds(120));
  ASSERT_EQ(r.exit_code, 0) << r;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["structure"]["dof"], 100000);
  EXPECT_EQ(j["modal"]["complete"], false);
  EXPECT_EQ(j["stations"].size(), 8u);
  EXPECT_EQ(j["stable"], true);
  ASSERT_GE(j["frequencies"].size(), 8u);
  for (int m = 1; m <= 8; ++m) {
    const double exact = 2.0 * std::sqrt(10.0) * std::sin(m * std::numbers::pi / 200002.0);
    const double got = j["frequencies"][m - 1].get<double>();
    EXPECT_LT(std::abs(got - exact) / exact, 1e-8) << "mode " << m;
  }
  EXPECT_THAT(j["closed_loop_model"].get<std::string>(), HasSubstr("reduced model"));
}

TEST_F(CliTest, DelayMarginJsonAndItsErrors) {
  const RunResult r = RunDofc({"design", Scenario("ex21.pbtxt"), "--delay-margin", "--rate", "100",
                               "--max-delay-steps", "60", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r;
  const json m = json::parse(r.out)["delay_margin"];
  EXPECT_EQ(m["rate_hz"], 100.0);
  const int d = m["max_stable_delay_steps"];
  EXPECT_GT(d, 0);
  EXPECT_NEAR(m["max_stable_delay_s"].get<double>(), d / 100.0, 1e-12);
  ASSERT_GT(m["curve"].size(), static_cast<size_t>(d));
  EXPECT_EQ(m["curve"][d]["stable"], true);
  EXPECT_EQ(m["curve"][d + 1]["stable"], false);
  EXPECT_EQ(m["curve"][0]["modes"].size(), 2u);
  // The scenario has run { rate_hz: 100 }: --rate may be left out.
  const RunResult s = RunDofc({"design", Scenario("ex21.pbtxt"), "--delay-margin", "--json"});
  ASSERT_EQ(s.exit_code, 0) << s;
  EXPECT_EQ(json::parse(s.out)["delay_margin"]["rate_hz"], 100.0);
  EXPECT_BAD_INPUT(RunDofc({"design", "--chain", "10", "--boundary", "FIXED_FIXED",
                            "--chain-springs", "10", "--stations", "2,9", "--added-damping",
                            "0.05,0.025", "--delay-margin"}),
                   {"--delay-margin needs the loop rate", "--rate"});
}

TEST_F(CliTest, ModelChainWithBadSpringsWritesNothing) {
  const std::string out = Path("never");
  EXPECT_BAD_INPUT(RunDofc({"model", "chain", "--chain", "10", "--boundary", "FIXED_FIXED",
                            "--chain-springs", "1,2,3", "--out", out}),
                   {"--chain-springs", "got 3 springs"});
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST_F(CliTest, ModelChainOutIsAFile) {
  const std::string file = Write("taken", "keep me\n");
  EXPECT_BAD_INPUT(
      RunDofc({"model", "chain", "--chain", "3", "--boundary", "FIXED_FIXED", "--out", file}),
      {"--out '" + file + "' is not a directory"});
  std::ifstream in(file);
  std::string kept;
  std::getline(in, kept);
  EXPECT_EQ(kept, "keep me");
}

TEST_F(CliTest, ModelChainRequiresItsFlags) {
  EXPECT_BAD_INPUT(RunDofc({"model", "chain", "--chain", "3"}),
                   {"--boundary is required", "dofc model chain --help"});
}

// ----------------------------------------------------------------------------------------------
// Issue 14: crashes with bad files and values, one validator for scenario and flags, memory
// estimated before it is allocated.

// A scenario of Ex. 2.1 with `run` (and `extra`) replaced, for the run's values.
std::string Ex21(const std::string& run, const std::string& extra = "") {
  return "structure {\n"                                                             // 1
         "  chain { dof: 10 masses: [1] springs: [10] boundary: FIXED_FIXED }\n"     // 2
         "  modal_damping: 0.005\n"                                                  // 3
         "}\n"                                                                       // 4
         "pairs { stations: [2, 9] }\n"                                              // 5
         "design { added_damping: [0.05, 0.025] }\n"                                 // 6
         "run {\n"                                                                   // 7
         "  " + run + "\n"                                                           // 8
         "}\n" + extra;                                                              // 9
}

TEST_F(CliTest, MatricesWithNoStoredStiffnessAreNotACrash) {
  // Was SIGSEGV in CheckSymmetric (maxCoeff of no entries), inline and from an all-zero K.mtx.
  const std::string s = Write("zero_k.pbtxt",
                              "structure { matrices { dof: 2 mass: [1, 0, 0, 1] stiffness: [0, "
                              "0, 0, 0] } }\n"
                              "pairs { stations: [1] }\n"
                              "design { added_damping: [0.05] }\n");
  EXPECT_BAD_INPUT(RunDofc({"design", s}),
                   {"added damping for mode 1 gives Lambda* = 0 because omega_1 = 0 (rigid-body "
                    "mode)"});
  const std::string empty_k = WriteMatrix("K0.mtx", 3, {});
  EXPECT_BAD_INPUT(RunDofc({"design", "--mass", Identity3(), "--stiffness", empty_k, "--stations",
                            "1", "--added-damping", "0.05"}),
                   {"rigid-body mode"});
}

TEST_F(CliTest, RunValuesOfTheScenarioAreCheckedWithTheirLine) {
  const std::string out = Path("t.csv");
  auto simulate = [&](const std::string& run) {
    return RunDofc({"simulate", Write("run.pbtxt", Ex21(run)), "--out", out});
  };
  const std::string s = Path("run.pbtxt");
  // Was "-9223372036854775808 steps".
  EXPECT_BAD_INPUT(simulate("duration_s: inf"),
                   {s + ":8: run.duration_s = inf: expected a finite run duration > 0 s"});
  EXPECT_BAD_INPUT(simulate("rate_hz: 1e-300"),
                   {s + ":7: run: duration 10 s at 1e-300 Hz is 0 steps, expected 1 to 10000000"});
  // Silently became 100 Hz.
  EXPECT_BAD_INPUT(simulate("rate_hz: -1 duration_s: 1"),
                   {s + ":8: run.rate_hz = -1: expected a finite loop rate in (0, 100000] Hz"});
  EXPECT_BAD_INPUT(simulate("rate_hz: nan duration_s: 1"), {s + ":8: run.rate_hz = nan"});
  EXPECT_BAD_INPUT(simulate("rate_hz: 100 duration_s: 1e308"),
                   {s + ":7: run: duration 1e+308 s at 100 Hz is inf steps"});
  EXPECT_FALSE(std::filesystem::exists(out)) << "nothing written on bad input";
}

TEST_F(CliTest, RunFlagsGetTheScenarioChecks) {
  const std::string out = Path("t.csv");
  const std::string ex21 = Scenario("ex21.pbtxt");
  EXPECT_BAD_INPUT(RunDofc({"simulate", ex21, "--out", out, "--duration", "1e308"}),
                   {"Command line: --duration with run { } at " + ex21 + ":13: duration 1e+308 s at "
                    "100 Hz is inf steps"});
  EXPECT_BAD_INPUT(RunDofc({"simulate", ex21, "--out", out, "--rate", "nan"}),
                   {"Command line: --rate = nan: expected a finite loop rate in (0, 100000] Hz"});
  EXPECT_BAD_INPUT(RunDofc({"simulate", ex21, "--out", out, "--duration", "-1"}),
                   {"Command line: --duration = -1: expected a finite run duration > 0 s"});
  EXPECT_BAD_INPUT(RunDofc({"simulate", ex21, "--out", out, "--rate", "0"}),
                   {"Command line: --rate = 0: expected"});
  EXPECT_BAD_INPUT(RunDofc({"testbed", "run", ex21, "--out", Path("tb"), "--duration", "inf"}),
                   {"Command line: --duration = inf"});
  EXPECT_BAD_INPUT(RunDofc({"testbed", "run", ex21, "--out", Path("tb"), "--watchdog", "nan"}),
                   {"Command line: --watchdog = nan"});
  EXPECT_BAD_INPUT(RunDofc({"testbed", "run", ex21, "--out", Path("tb"), "--time-limit", "0"}),
                   {"Command line: --time-limit = 0: expected a finite value in (0, 2592000] s"});
  EXPECT_BAD_INPUT(RunDofc({"coordinator", "--scenario", ex21, "--domain", "7", "--rate", "-5"}),
                   {"Command line: --rate = -5"});
  EXPECT_BAD_INPUT(RunDofc({"plant", "--scenario", ex21, "--domain", "7", "--duration", "nan"}),
                   {"Command line: --duration = nan"});
  EXPECT_BAD_INPUT(RunDofc({"sa", "--station", "2", "--domain", "7", "--peer-deadline", "inf"}),
                   {"Command line: --peer-deadline = inf"});
  EXPECT_FALSE(std::filesystem::exists(out));
  EXPECT_FALSE(std::filesystem::exists(Path("tb"))) << "refused before the output directory";
}

TEST_F(CliTest, DesignFlagsGetTheScenarioChecks) {
  const std::string ex21 = Scenario("ex21.pbtxt");
  // Both were accepted (the scenario refuses them).
  EXPECT_BAD_INPUT(RunDofc({"design", ex21, "--pair-mass", "-1"}),
                   {"Command line: --pair-mass = -1: expected a finite value >= 0 kg"});
  EXPECT_BAD_INPUT(RunDofc({"design", ex21, "--sensor-lag", "nan"}),
                   {"Command line: --sensor-lag = nan: expected a finite value in [0, "
                    "1000000000] 1/s"});
  EXPECT_BAD_INPUT(RunDofc({"design", ex21, "--pair-mass", "1e300"}),
                   {"Command line: --pair-mass = 1e+300: expected at most 1000 x the structure's "
                    "total mass 10 kg"});
  EXPECT_BAD_INPUT(RunDofc({"design", ex21, "--added-damping", "0.05,inf"}),
                   {"Command line: --added-damping[2] = inf"});
  EXPECT_BAD_INPUT(RunDofc({"design", ex21, "--delay-margin", "--rate", "-1"}),
                   {"Command line: --rate = -1"});
  const RunResult ok = RunDofc({"design", ex21, "--pair-mass", "0.1", "--sensor-lag", "0"});
  EXPECT_EQ(ok.exit_code, 0) << ok;
}

TEST_F(CliTest, AbsurdPairMassInTheScenarioIsRefusedWithItsLine) {
  // 1e300 kg gave subnormal trajectories and "dofc: failed: stod" from the launcher.
  const std::string s = Write("heavy.pbtxt", "structure { chain { dof: 10 masses: [1] springs: "
                                             "[10] boundary: FIXED_FIXED } modal_damping: 0.005 }\n"
                                             "pairs { stations: [2, 9]\n"
                                             "  mass: 1e300 }\n"
                                             "design { added_damping: [0.05, 0.025] }\n");
  EXPECT_BAD_INPUT(RunDofc({"testbed", "run", s, "--out", Path("tb")}),
                   {s + ":3: pairs.mass = 1e+300: expected at most 1000 x the structure's total "
                        "mass 10 kg"});
  EXPECT_FALSE(std::filesystem::exists(Path("tb")));
}

TEST_F(CliTest, NetworkDelaysLongerThanTheRunAreRefusedBeforeTheTestbedStarts) {
  // Accepted, then SIGSEGV in the report step.
  const std::string s =
      Write("delay.pbtxt", Ex21("rate_hz: 100 duration_s: 2", "network {\n  rule { delay_ms: 1e308 }\n}\n"));
  EXPECT_BAD_INPUT(RunDofc({"testbed", "run", s, "--out", Path("tb")}),
                   {s + ":11: network.rule[0].delay_ms = 1e+308: expected a delay no longer than "
                        "the run (2000 ms)"});
  const std::string p = Write(
      "pareto.pbtxt",
      Ex21("rate_hz: 100 duration_s: 2",
           "network {\n  rule { jitter { distribution: PARETO scale_ms: 2 shape: 1e-300 } }\n}\n"));
  EXPECT_BAD_INPUT(RunDofc({"testbed", "run", p, "--out", Path("tb")}),
                   {p + ":11: network.rule[0].jitter.shape = 1e-300"});
  EXPECT_FALSE(std::filesystem::exists(Path("tb")));
}

TEST_F(CliTest, ModelsThatCannotFitAreRefusedBeforeTheyAreAllocated) {
  // Each was std::bad_alloc, exit 1 (/dev/zero after 3 GB of RSS).
  const std::string chain = Write("huge.pbtxt",
                                  "structure {\n"
                                  "  chain { dof: 100000000 masses: [1] springs: [10] boundary: "
                                  "FIXED_FIXED }\n"
                                  "}\n"
                                  "pairs { stations: [2, 9] }\n"
                                  "design { added_damping: [0.05, 0.025] }\n");
  EXPECT_BAD_INPUT(RunDofc({"design", chain}),
                   {chain + ":2: structure.chain: Chain: N = 1e+08 DOF", "GB as a sparse model",
                    "use a smaller model"});
  EXPECT_BAD_INPUT(RunDofc({"design", "--chain", "100000000", "--boundary", "FIXED_FIXED",
                            "--stations", "2", "--added-damping", "0.05"}),
                   {"Command line (--chain 100000000", "N = 1e+08 DOF"});
  const std::string big = Write("big.mtx",
                                "%%MatrixMarket matrix coordinate real symmetric\n"
                                "1000000000 1000000000 1\n1 1 1\n");
  EXPECT_BAD_INPUT(RunDofc({"design", "--mass", big, "--stiffness", big, "--stations", "1",
                            "--added-damping", "0.05"}),
                   {big + ":2: Matrix Market size line: N = 1e+09 DOF", "use a smaller model"});
  EXPECT_BAD_INPUT(RunDofc({"design", "--mass", "/dev/zero", "--stiffness", Chain3(), "--stations",
                            "1", "--added-damping", "0.05"},
                           std::chrono::seconds(20)),
                   {"/dev/zero:1: Matrix Market: line 1 is longer than 8388608 bytes"});
}

TEST(ProcessRunner, KillsTheChildOnTimeout) {
  // A child that outlives the deadline is killed; `dofc design` of a large dense problem takes
  // far longer than 1 ms.
  const RunResult r = RunDofc({"design", "--chain", "1500", "--boundary", "FIXED_FIXED",
                               "--stations", "1", "--rate-diag", "1"},
                              std::chrono::milliseconds(1));
  EXPECT_TRUE(r.timed_out);
  EXPECT_EQ(r.exit_code, 128 + SIGKILL);
}

// ----------------------------------------------------------------------------------------------
// Issue 13: the certificate covers the loop that flies.

// The 30-mass cantilever of the issue with 3 pairs; `extra` picks the criterion and the rate.
std::vector<std::string> Cantilever(std::vector<std::string> extra) {
  std::vector<std::string> a = {"design",          "--chain",         "30",
                                "--chain-springs", "100",             "--boundary",
                                "FIXED_FREE",      "--modal-damping", "0.005",
                                "--place",         "3",               "--added-damping",
                                "0.05,0.04,0.03"};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

TEST_F(CliTest, ThesisCriterionOnTheCantileverIsNotCertifiedAt200Hz) {
  const RunResult r = RunDofc(Cantilever({"--criterion", "thesis", "--rate", "200"}));
  EXPECT_EQ(r.exit_code, 3) << r;
  EXPECT_THAT(r.err, HasSubstr("the sampled loop at 200 Hz is unstable"));
  EXPECT_THAT(r.err, ContainsRegex("mode [0-9]+ \\([0-9.]+ rad/s open loop"));
  EXPECT_THAT(r.err, HasSubstr("leaves the unit circle"));
  EXPECT_THAT(r.err, HasSubstr("use --criterion conditioning"));
  EXPECT_THAT(r.out, HasSubstr("Stability certificate: NOT CERTIFIED"));
  EXPECT_THAT(r.out, ContainsRegex("\\[FAIL\\] spectral radius of the sampled loop < 1 +[0-9.e+]+ >= 1"));
  const RunResult j = RunDofc(Cantilever({"--criterion", "thesis", "--rate", "200", "--json"}));
  EXPECT_EQ(j.exit_code, 3) << j;
  const json d = json::parse(j.out);
  EXPECT_EQ(d["stable"], false);
  EXPECT_EQ(d["certificate"]["continuous_stable"], true);
  const json& s = d["certificate"]["sampled"];
  EXPECT_EQ(s["rate_hz"], 200.0);
  EXPECT_EQ(s["stable"], false);
  EXPECT_EQ(s["delay_steps"], 0);
  EXPECT_GT(s["spectral_radius"].get<double>(), 1e3);
  EXPECT_TRUE(s["worst_mode"]["mode"].is_number()) << s;
}

TEST_F(CliTest, DefaultPlacementOnTheCantileverFliesAt200Hz) {
  const RunResult r = RunDofc(Cantilever({"--rate", "200", "--json"}));
  ASSERT_EQ(r.exit_code, 0) << r;
  const json d = json::parse(r.out);
  EXPECT_EQ(d["stations_placed_by"], "conditioning");
  EXPECT_EQ(d["stable"], true);
  EXPECT_LT(d["certificate"]["sampled"]["spectral_radius"].get<double>(), 1.0);
  EXPECT_EQ(d["certificate"]["sampled"]["stable"], true);
  // Without a rate the sampled loop is not checked, and the JSON says so.
  const RunResult none = RunDofc(Cantilever({"--json"}));
  ASSERT_EQ(none.exit_code, 0) << none;
  EXPECT_TRUE(json::parse(none.out)["certificate"]["sampled"].is_null());
  const RunResult text = RunDofc(Cantilever({}));
  EXPECT_THAT(text.out, HasSubstr("sampled loop: not checked (no loop rate: give --rate HZ)"));
}

TEST_F(CliTest, ScenarioRateIsTheSampledCertificatesRate) {
  const RunResult r = RunDofc({"design", Scenario("ex21.pbtxt"), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r;
  const json d = json::parse(r.out);
  EXPECT_EQ(d["certificate"]["sampled"]["rate_hz"], 100.0);  // ex21.pbtxt's run, or 100 Hz
  EXPECT_EQ(d["certificate"]["sampled"]["stable"], true);
}

TEST_F(CliTest, EveryCertificateLineAgreesWithItsNumbers) {
  // The issue's case: gains of 6e9 make D + B1's smallest eigenvalue (positive) fall under the
  // tolerance; [FAIL] must then show value <= tolerance, never a bare positive number.
  for (const auto& extra : {std::vector<std::string>{"--criterion", "thesis", "--max-condition",
                                                     "1e12"},
                            std::vector<std::string>{}}) {
    const RunResult r = RunDofc(Cantilever(extra));
    const std::regex line("\\[(PASS|FAIL)\\] .*? ([-+0-9.e]+) (>=|>|<=|<) ([-+0-9.e]+)  \\(");
    int checked = 0;
    std::stringstream ss(r.out);
    for (std::string l; std::getline(ss, l);) {
      std::smatch m;
      if (!std::regex_search(l, m, line)) continue;
      const double v = std::stod(m[2].str()), t = std::stod(m[4].str());
      const std::string rel = m[3].str();
      const bool holds = rel == ">" ? v > t : rel == ">=" ? v >= t : rel == "<" ? v < t : v <= t;
      EXPECT_TRUE(holds) << l;
      EXPECT_EQ(m[1].str() == "PASS", rel[0] == '>') << l;
      ++checked;
    }
    EXPECT_EQ(checked, 4) << r.out;
  }
}

TEST_F(CliTest, IllConditionedStationsAreRefusedUnlessTheLimitIsRaised) {
  const RunResult r = RunDofc(Cantilever({"--criterion", "thesis", "--max-condition", "100"}));
  EXPECT_BAD_INPUT(r, {"ill-conditioned", "limit 100", "--criterion conditioning",
                       "--max-condition"});
}

// ----------------------------------------------------------------------------------------------
// Issue 16 (design side): communication-aware gains.

std::vector<std::string> SixteenPairChain(std::vector<std::string> extra) {
  std::vector<std::string> a = {"design", "--chain", "64", "--chain-springs", "10", "--boundary",
                                "FIXED_FIXED", "--modal-damping", "0.005", "--stations",
                                "2,6,10,14,18,22,26,30,34,38,42,46,50,54,58,62", "--added-damping",
                                "0.03,0.03,0.03,0.03,0.03,0.03,0.03,0.03,0.03,0.03,0.03,0.03,0.03,"
                                "0.03,0.03,0.03"};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

TEST_F(CliTest, NeighborGraphGivesSparsePsdGainsAndItsTraffic) {
  const RunResult r = RunDofc(SixteenPairChain({"--communication", "neighbors:1", "--json"}));
  ASSERT_EQ(r.exit_code, 0) << r;
  const json d = json::parse(r.out);
  const json& c = d["communication"];
  EXPECT_EQ(c["spec"], "neighbors:1");
  ASSERT_EQ(c["edges"].size(), 15u);  // a chain of neighbours
  EXPECT_EQ(c["edges"][0], json({2, 6}));
  EXPECT_EQ(c["messages_per_step"], 30);
  EXPECT_EQ(d["stable"], true);
  const json& g = d["rate_gain"];
  for (size_t i = 0; i < 16; ++i) {
    for (size_t j = 0; j < 16; ++j) {
      if (i != j && (i > j ? i - j : j - i) > 1) {
        EXPECT_EQ(g[i][j].get<double>(), 0.0) << i << "," << j;
      }
    }
  }
  EXPECT_LT(c["rate_gain_fit"]["objective"].get<double>(),
            c["rate_gain_fit"]["objective_projected_full_law"].get<double>());
  ASSERT_EQ(c["modes"].size(), 19u);  // 16 targeted + 3 residual
  EXPECT_TRUE(c["modes"][15]["targeted"].get<bool>());
  EXPECT_FALSE(c["modes"][16]["targeted"].get<bool>());
  const RunResult text = RunDofc(SixteenPairChain({"--communication", "neighbors:1"}));
  EXPECT_THAT(text.out, HasSubstr("30 measurement messages per step instead of 240"));
}

// The README's showcase (deploy/scenarios/plate32: a 364-DOF FE plate from Matrix Market, 32
// pairs) designs and certifies on each of its graphs, with zeros outside the graph and the
// traffic of its edges; the sparser graph sends fewer messages. Three designs, ~10 s.
TEST_F(CliTest, PlateShowcaseCertifiesOnEachGraphWithItsTraffic) {
  std::vector<int> messages;
  for (const char* graph : {"neighbors1", "neighbors2", "full"}) {
    SCOPED_TRACE(graph);
    const RunResult r =
        RunDofc({"design", Scenario(std::string("plate32/plate32_") + graph + ".pbtxt"), "--json"});
    ASSERT_EQ(r.exit_code, 0) << r;
    const json d = json::parse(r.out);
    EXPECT_EQ(d["stable"], true);
    ASSERT_EQ(d["stations"].size(), 32u);
    EXPECT_EQ(d["structure"]["dof"], 364);
    const json& c = d["communication"];
    EXPECT_EQ(c["messages_per_step"].get<size_t>(), 2 * c["edges"].size());
    std::map<int, size_t> index;
    for (size_t i = 0; i < 32; ++i) index[d["stations"][i].get<int>()] = i;
    std::vector<std::vector<bool>> edge(32, std::vector<bool>(32, false));
    for (const auto& e : c["edges"]) {
      const size_t i = index.at(e[0].get<int>()), j = index.at(e[1].get<int>());
      edge[i][j] = edge[j][i] = true;
    }
    for (size_t i = 0; i < 32; ++i) {
      for (size_t j = 0; j < 32; ++j) {
        if (i == j || edge[i][j]) continue;
        EXPECT_EQ(d["rate_gain"][i][j].get<double>(), 0.0) << i << "," << j;
      }
    }
    messages.push_back(c["messages_per_step"].get<int>());
  }
  EXPECT_LT(messages[0], messages[1]);
  EXPECT_EQ(messages[2], 32 * 31);
}

TEST_F(CliTest, CommunicationSweepRunsFromDecentralizedToFull) {
  const RunResult r = RunDofc(SixteenPairChain({"--communication-sweep", "--json"}));
  ASSERT_EQ(r.exit_code, 0) << r;
  const json rows = json::parse(r.out)["communication_sweep"];
  ASSERT_GE(rows.size(), 5u);
  EXPECT_EQ(rows.front()["spec"], "decentralized");
  EXPECT_EQ(rows.front()["messages_per_step"], 0);
  EXPECT_EQ(rows[1]["spec"], "neighbors:1");
  EXPECT_EQ(rows.back()["spec"], "full");
  EXPECT_EQ(rows.back()["messages_per_step"], 240);
  for (size_t i = 1; i < rows.size(); ++i) {
    EXPECT_GE(rows[i]["messages_per_step"].get<int>(), rows[i - 1]["messages_per_step"].get<int>());
    EXPECT_EQ(rows[i]["stable"], true);
  }
  EXPECT_NEAR(rows.back()["min_targeted_damping_ratio"].get<double>(), 0.035, 1e-3);
}

TEST_F(CliTest, BadCommunicationSpecIsBadInput) {
  EXPECT_BAD_INPUT(RunDofc(SixteenPairChain({"--communication", "edges:2-7"})),
                   {"--communication", "station 7 carries no pair"});
  EXPECT_BAD_INPUT(RunDofc(SixteenPairChain({"--communication", "ring"})),
                   {"'ring'", "neighbors:K"});
}

// ----------------------------------------------------------------------------------------------
// Issue 18: the design output agrees with itself, text and JSON.

// A 30-mass free-free chain (one rigid-body mode), 3 pairs placed.
std::vector<std::string> FreeFree(std::vector<std::string> extra) {
  std::vector<std::string> args = {"--chain",         "30", "--boundary",      "FREE_FREE",
                                   "--chain-springs", "10", "--modal-damping", "0.005",
                                   "--place",         "3"};
  args.insert(args.end(), extra.begin(), extra.end());
  return args;
}

// The rows of the text's "Modes" table (lines "  <mode> ..." after its header).
std::vector<int> ModeRows(const std::string& text) {
  std::vector<int> rows;
  const auto at = text.find("\nModes (");
  if (at == std::string::npos) return rows;
  std::istringstream in(text.substr(at + 1));
  std::string line;
  std::getline(in, line);  // "Modes (...):"
  std::getline(in, line);  // column header
  while (std::getline(in, line)) {
    std::smatch m;
    if (!std::regex_match(line, m, std::regex(R"(\s+(\d+)\s+.*)"))) break;
    rows.push_back(std::stoi(m[1].str()));
  }
  return rows;
}

TEST_F(CliTest, FreeFreeModesTableHasOneRowPerModeAsTheJson) {
  std::vector<std::string> design = {"design"};
  for (const auto& a :
       FreeFree({"--rate-diag", "0.1,0.1,0.1", "--displacement-diag", "0.25,0.25,0.25"})) {
    design.push_back(a);
  }
  auto json_args = design;
  json_args.push_back("--json");
  const RunResult r = RunDofc(json_args);
  ASSERT_EQ(r.exit_code, 0) << r;
  const json j = json::parse(r.out);
  ASSERT_EQ(j["frequencies"].size(), 30u);
  EXPECT_EQ(j["open_loop"].size(), 30u) << "one open-loop entry per mode";
  EXPECT_EQ(j["closed_loop"].size(), 30u) << "one closed-loop entry per mode";
  EXPECT_EQ(j["modal"]["rigid_modes"], 1);
  for (size_t i = 0; i < 30; ++i) {
    EXPECT_EQ(j["open_loop"][i]["mode"], i + 1);
    EXPECT_EQ(j["closed_loop"][i]["mode"], i + 1);
    // The open-loop entry of mode i is mode i: its frequency is the modal one.
    EXPECT_NEAR(j["open_loop"][i]["frequency"].get<double>(), j["frequencies"][i].get<double>(),
                1e-6 * (1.0 + j["frequencies"][i].get<double>()))
        << "mode " << i + 1;
  }
  // Every eigenvalue is still there, with the mode it belongs to (the rigid mode's two).
  EXPECT_EQ(j["open_loop_poles"].size(), 31u);
  const RunResult text = RunDofc(design);
  ASSERT_EQ(text.exit_code, 0) << text;
  std::vector<int> expected(30);
  for (int i = 0; i < 30; ++i) expected[static_cast<size_t>(i)] = i + 1;
  EXPECT_EQ(ModeRows(text.out), expected) << text.out;
}

TEST_F(CliTest, PlaceRankingIsTheCriterionsChoiceWithTiesExplained) {
  std::vector<std::string> place = {"place"};
  for (const auto& a : FreeFree({"--json"})) place.push_back(a);
  const RunResult r = RunDofc(place);
  ASSERT_EQ(r.exit_code, 0) << r;
  const json j = json::parse(r.out);
  std::vector<int> top3;
  for (size_t i = 0; i < 3; ++i) top3.push_back(j["thesis_ranking"][i]["station"]);
  std::sort(top3.begin(), top3.end());
  json thesis;
  for (const auto& p : j["placements"]) {
    if (p["criterion"] == "thesis") thesis = p["stations"];
  }
  EXPECT_EQ(json(top3), thesis) << "the ranking's first three are the thesis criterion's choice";
  // Ties are ranked by station number, lower first, and flagged.
  for (size_t i = 1; i < j["thesis_ranking"].size(); ++i) {
    const auto& a = j["thesis_ranking"][i - 1];
    const auto& b = j["thesis_ranking"][i];
    if (a["tie_group"] == b["tie_group"]) {
      EXPECT_LT(a["station"].get<int>(), b["station"].get<int>());
      EXPECT_TRUE(a["tied"].get<bool>() && b["tied"].get<bool>());
    } else {
      EXPECT_GE(a["row_min"].get<double>(), b["row_min"].get<double>());
    }
  }
  EXPECT_THAT(j["thesis_tie_rule"].get<std::string>(), HasSubstr("lower first"));
  // The design's choice with the thesis criterion is the same set.
  std::vector<std::string> design = {"design"};
  for (const auto& a : FreeFree({"--criterion", "thesis", "--rate-diag", "0.1,0.1,0.1",
                                 "--displacement-diag", "0.25,0.25,0.25", "--json"})) {
    design.push_back(a);
  }
  const RunResult d = RunDofc(design);
  ASSERT_EQ(d.exit_code, 0) << d;
  EXPECT_EQ(json::parse(d.out)["stations"], thesis);
}

TEST_F(CliTest, StiffnessFailureSuggestsDisplacementGainNotDamping) {
  std::vector<std::string> design = {"design"};
  for (const auto& a : FreeFree({"--rate-diag", "0.1,0.1,0.1"})) design.push_back(a);
  const RunResult r = RunDofc(design);
  EXPECT_EQ(r.exit_code, 3) << r;
  EXPECT_THAT(r.out, HasSubstr("[FAIL] K + B2 > 0"));
  EXPECT_THAT(r.err, HasSubstr("K + B2 > 0 fails"));
  EXPECT_THAT(r.err, HasSubstr("--displacement-diag"));
  EXPECT_THAT(r.err, HasSubstr("rigid-body mode"));
  EXPECT_THAT(r.err, Not(HasSubstr("structural damping"))) << "D + B1 holds: no damping advice";
}

TEST_F(CliTest, ZeroDisplacementEntryIsAccepted) {
  const RunResult r =
      RunDofc({"design", "--chain", "10", "--chain-springs", "10", "--boundary", "FIXED_FIXED",
               "--modal-damping", "0.005", "--stations", "2,9", "--added-damping", "0.05,0.025",
               "--displacement-diag", "0.25,0", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["displacement_diag"], json({0.25, 0.0}));
  EXPECT_EQ(j["stable"], true);
  EXPECT_BAD_INPUT(RunDofc({"design", "--chain", "10", "--chain-springs", "10", "--boundary",
                            "FIXED_FIXED", "--stations", "2,9", "--added-damping", "0.05,0.025",
                            "--displacement-diag", "0.25,-1"}),
                   {"--displacement-diag[2]"});
}

TEST_F(CliTest, RateAloneChecksTheSampledLoop) {
  const RunResult r = RunDofc({"design", "--chain", "10", "--chain-springs", "10", "--boundary",
                               "FIXED_FIXED", "--modal-damping", "0.005", "--stations", "2,9",
                               "--added-damping", "0.05,0.025", "--rate", "100"});
  ASSERT_EQ(r.exit_code, 0) << r;
  EXPECT_THAT(r.out, HasSubstr("sampled loop at 100 Hz"));
  EXPECT_THAT(r.out, Not(HasSubstr("not checked")));
  const RunResult j = RunDofc({"design", "--chain", "10", "--chain-springs", "10", "--boundary",
                               "FIXED_FIXED", "--modal-damping", "0.005", "--stations", "2,9",
                               "--added-damping", "0.05,0.025", "--rate", "100", "--json"});
  ASSERT_EQ(j.exit_code, 0) << j;
  EXPECT_EQ(json::parse(j.out)["certificate"]["sampled"]["rate_hz"], 100.0);
}

TEST_F(CliTest, DelayMarginNamesTheModeThatLeavesTheUnitCircleFirst) {
  const RunResult r = RunDofc(
      {"design", Scenario("ex21.pbtxt"), "--delay-margin", "--max-delay-steps", "80", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r;
  const json m = json::parse(r.out)["delay_margin"];
  ASSERT_EQ(m["curve"].size(), 81u) << "--max-delay-steps 80 is honoured";
  EXPECT_EQ(m["searched_delay_steps"], 80);
  const int d = m["max_stable_delay_steps"];
  const json first = m["first_unstable"];
  ASSERT_TRUE(first.is_object()) << m.dump(1).substr(0, 2000);
  EXPECT_EQ(first["delay_steps"], d + 1);
  EXPECT_NEAR(first["delay_s"].get<double>(), (d + 1) / 100.0, 1e-12);
  ASSERT_TRUE(first["mode"].is_number());
  EXPECT_GT(first["frequency"].get<double>(), 0.0);
  EXPECT_GE(first["spectral_radius"].get<double>(), 1.0);
  // Every unstable point of the curve names its mode; stable ones none.
  for (const auto& pt : m["curve"]) {
    EXPECT_EQ(pt["unstable_mode"].is_object(), !pt["stable"].get<bool>()) << pt;
  }
  const RunResult text =
      RunDofc({"design", Scenario("ex21.pbtxt"), "--delay-margin", "--max-delay-steps", "80"});
  ASSERT_EQ(text.exit_code, 0) << text;
  EXPECT_THAT(text.out, HasSubstr("at " + std::to_string(d + 1) + " periods"));
  EXPECT_THAT(text.out, HasSubstr("mode " + std::to_string(first["mode"].get<int>()) + " ("));
  EXPECT_THAT(text.out, HasSubstr("leaves the unit circle first"));
  EXPECT_THAT(text.out, HasSubstr("\n        80 "));  // the last row of the curve
}

TEST_F(CliTest, SaHelpShowsTheModeWordsAndTestbedHelpTheDefaultDirectory) {
  const RunResult sa = RunDofc({"sa", "--help"});
  ASSERT_EQ(sa.exit_code, 0) << sa;
  EXPECT_THAT(sa.out, HasSubstr("lockstep|realtime"));
  EXPECT_THAT(sa.out, Not(HasSubstr("BOOLEAN")));
  EXPECT_THAT(sa.out, Not(HasSubstr("->")));
  const RunResult run = RunDofc({"testbed", "run", "--help"});
  ASSERT_EQ(run.exit_code, 0) << run;
  EXPECT_THAT(run.out, HasSubstr("./testbed-<ns>"));
  const RunResult top = RunDofc({"--help"});
  EXPECT_THAT(top.out, HasSubstr("mass-normalised (Phi^T M Phi = I)"));
  EXPECT_THAT(top.out, HasSubstr("largest |entry|"));
}

}  // namespace
