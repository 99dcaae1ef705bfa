// Seeded input fuzzer (issue 14): a few hundred mutations of the shipped scenarios
// (deploy/scenarios) and of small Matrix Market files — deleted, duplicated and truncated lines,
// numbers replaced by extremes (0, -1, 1e308, inf, nan, huge counts), garbage bytes — each run
// as a real `dofc design` or `dofc simulate` subprocess under a time limit and a 2 GiB address
// space. Every case must end with exit 0, 2 or 3 (4 from `simulate`: the interlock stopped a
// diverging loop) (no signal, no hang); on exit 2 stdout is empty
// and the last stderr line names the input file; a refused simulate leaves no output file.
//
// Reproduce a failure: DOFC_FUZZ_SEED=<seed> dofc_input_fuzz_test --gtest_filter=<test>; the
// failing case's files are kept and their directory printed.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <stdlib.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "process_runner.hpp"

namespace {

namespace fs = std::filesystem;
using dofc::testing::RunBinary;
using dofc::testing::RunResult;

constexpr uint64_t kDefaultSeed = 14;  // the issue's number; DOFC_FUZZ_SEED overrides it
constexpr rlim_t kAddressSpaceBytes = rlim_t{2} << 30;
constexpr auto kCaseDeadline = std::chrono::seconds(30);
constexpr int kScenarioShards = 4;
constexpr int kScenarioCasesPerShard = 70;
constexpr int kMatrixShards = 2;
constexpr int kMatrixCasesPerShard = 60;

uint64_t BaseSeed() {
  const char* env = std::getenv("DOFC_FUZZ_SEED");
  return env != nullptr && *env != '\0' ? std::strtoull(env, nullptr, 10) : kDefaultSeed;
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Printable form of a (possibly binary) input for failure messages.
std::string Printable(const std::string& text, size_t limit = 1500) {
  std::string out;
  for (size_t i = 0; i < text.size() && i < limit; ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c == '\n' || (c >= 0x20 && c < 0x7f)) {
      out += static_cast<char>(c);
    } else {
      static const char* kHex = "0123456789abcdef";
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  if (text.size() > limit) out += "...";
  return out;
}

std::string LastLine(const std::string& text) {
  std::string t = text;
  while (!t.empty() && t.back() == '\n') t.pop_back();
  const size_t at = t.rfind('\n');
  return at == std::string::npos ? t : t.substr(at + 1);
}

// The mutations, all drawn from one seeded generator.
class Mutator {
 public:
  explicit Mutator(uint64_t seed) : rng_(seed) {}

  size_t Below(size_t n) {
    return n == 0 ? 0 : std::uniform_int_distribution<size_t>(0, n - 1)(rng_);
  }

  // One to three mutations of `text`.
  std::string Mutate(std::string text) {
    const size_t count = 1 + Below(3);
    for (size_t i = 0; i < count; ++i) text = MutateOnce(std::move(text));
    return text;
  }

 private:
  static std::vector<std::string> SplitLines(const std::string& text) {
    std::vector<std::string> lines;
    std::stringstream ss(text);
    std::string line;
    while (std::getline(ss, line)) lines.push_back(line);
    return lines;
  }
  static std::string JoinLines(const std::vector<std::string>& lines) {
    std::string out;
    for (const auto& l : lines) out += l + "\n";
    return out;
  }

  // Start and length of every number token (not part of a name such as "ex21" or "sa-2").
  static std::vector<std::pair<size_t, size_t>> Numbers(const std::string& t) {
    std::vector<std::pair<size_t, size_t>> found;
    auto name_char = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; };
    for (size_t i = 0; i < t.size();) {
      const bool starts = std::isdigit(static_cast<unsigned char>(t[i])) &&
                          (i == 0 || (!name_char(t[i - 1]) && t[i - 1] != '.'));
      if (!starts) {
        ++i;
        continue;
      }
      size_t j = i;
      while (j < t.size() &&
             (std::isdigit(static_cast<unsigned char>(t[j])) || t[j] == '.' || t[j] == 'e' ||
              t[j] == 'E' ||
              ((t[j] == '-' || t[j] == '+') && (t[j - 1] == 'e' || t[j - 1] == 'E')))) {
        ++j;
      }
      const size_t begin = i > 0 && t[i - 1] == '-' ? i - 1 : i;
      found.emplace_back(begin, j - begin);
      i = j;
    }
    return found;
  }

  std::string MutateOnce(std::string text) {
    static const std::array<const char*, 20> kExtremes = {
        "0",          "-1",         "1e308",      "-1e308",     "inf",
        "-inf",       "nan",        "1e-300",     "4.9e-324",   "100000000",
        "1000000000", "4294967295", "4294967296", "2147483648", "18446744073709551616",
        "0.5",        "3",          "1e6",        "-0",         "1e309"};
    std::vector<std::string> lines = SplitLines(text);
    switch (Below(7)) {
      case 0:  // delete a line
        if (!lines.empty())
          lines.erase(lines.begin() + static_cast<std::ptrdiff_t>(Below(lines.size())));
        return JoinLines(lines);
      case 1: {  // duplicate a line
        if (lines.empty()) return text;
        const size_t at = Below(lines.size());
        lines.insert(lines.begin() + static_cast<std::ptrdiff_t>(at), lines[at]);
        return JoinLines(lines);
      }
      case 2:
      case 3: {  // a number becomes an extreme (the most useful mutation: twice the weight)
        const auto numbers = Numbers(text);
        if (numbers.empty()) return text;
        const auto [at, len] = numbers[Below(numbers.size())];
        return text.replace(at, len, kExtremes[Below(kExtremes.size())]);
      }
      case 4: {  // garbage bytes
        static const std::string kBytes = std::string("{}[]:\",#-.\n\t ", 13) + '\0' + "\xff\x80";
        std::string garbage;
        const size_t n = 1 + Below(16);
        for (size_t i = 0; i < n; ++i) {
          garbage += Below(3) == 0 ? static_cast<char>(Below(256)) : kBytes[Below(kBytes.size())];
        }
        return text.insert(Below(text.size() + 1), garbage);
      }
      case 5:  // truncation
        return text.substr(0, Below(text.size() + 1));
      default: {  // delete a span of characters
        const size_t at = Below(text.size() + 1);
        return text.erase(at, 1 + Below(12));
      }
    }
  }

  std::mt19937_64 rng_;
};

// A scenario with the optional sections the shipped ones lack (pair masses, lags, actuators,
// network delays and jitters, run), so their numbers get mutated too.
constexpr char kRichScenario[] = R"pb(name: "rich"
                                      structure {
                                        chain {
                                          dof: 10
                                          masses: [ 1 ]
                                          springs: [ 10 ]
                                          boundary: FIXED_FIXED
                                        }
                                        modal_damping_ratios: [ 0.005, 0.01 ]
                                      }
                                      pairs {
                                        stations: [ 2, 9 ]
                                        mass: 0.1
                                      }
                                      design {
                                        added_damping: [ 0.05, 0.025 ]
                                        sensor_lag_beta: 50
                                        actuator { beta1: 40 beta2: 900 saturation: 20 }
                                        residual_modes: 4
                                        max_condition: 1e8
                                      }
                                      initial {
                                        modal_displacement: [ 1, 0.5 ]
                                        modal_velocity: [ 0, 0.1 ]
                                      }
                                      run { mode: LOCKSTEP rate_hz: 200 duration_s: 3 }
                                      network {
                                        seed: 7
                                        rule { to: "plant" delay_ms: 10 }
                                        rule { from: "sa-2" to: "sa-9" delay_ms: 5 start_s: 0 }
                                        max_data_age_ms: 500
                                      }
)pb";

constexpr char kJitterScenario[] = R"pb(name: "jitter"
                                        structure {
                                          chain {
                                            dof: 6
                                            masses: [ 1, 2, 1, 2, 1, 2 ]
                                            springs: [ 10 ]
                                            boundary: FIXED_FREE
                                          }
                                          rayleigh { alpha: 0.01 beta: 0.001 }
                                        }
                                        pairs { place: 2 criterion: CONDITIONING }
                                        design {
                                          rate_diag: [ 0.1, 0.1 ]
                                          displacement_diag: [ 0.2, 0.2 ]
                                        }
                                        run { rate_hz: 100 duration_s: 2 }
                                        network {
                                          rule {
                                            to: "plant"
                                            jitter { distribution: PARETO scale_ms: 2 shape: 1.5 }
                                          }
                                          rule {
                                            from: "plant"
                                            loss: 0.1
                                            burst_loss { p_good_to_bad: 0.05 p_bad_to_good: 0.25 }
                                          }
                                          partition {
                                            nodes: [ "sa-1" ]
                                            start_s: 1
                                            end_s: 1.5
                                          }
                                          crash { node: "sa-1" at_s: 0.5 restart_s: 1 }
                                        }
)pb";

// A 4-DOF chain as Matrix Market files: M diagonal (general), K tridiagonal (symmetric, lower).
constexpr char kMass[] =
    "%%MatrixMarket matrix coordinate real general\n% lumped masses\n4 4 4\n1 1 1\n2 2 2\n"
    "3 3 1.5\n4 4 1\n";
constexpr char kStiffness[] =
    "%%MatrixMarket matrix coordinate real symmetric\n4 4 7\n1 1 20\n2 1 -10\n2 2 20\n3 2 -10\n"
    "3 3 20\n4 3 -10\n4 4 10\n";

class FuzzTest : public ::testing::TestWithParam<int> {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "dofc_fuzz_XXXXXX").string();
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override {
    if (HasFailure()) {
      std::cerr << "fuzz: failing cases kept in " << dir_ << '\n';
    } else {
      fs::remove_all(dir_);
    }
  }

  // A new directory for one case.
  fs::path CaseDir(const std::string& name) const {
    const fs::path d = dir_ / name;
    fs::create_directories(d);
    return d;
  }

  static void Write(const fs::path& p, const std::string& text) {
    std::ofstream(p, std::ios::binary) << text;
  }

  // Runs one case and checks the contract. `input` is the mutated file the messages must name,
  // `output` the file a refused run must not leave behind (empty: none).
  void RunCase(const std::string& label, uint64_t seed, const std::vector<std::string>& args,
               const fs::path& input, const std::string& text, const fs::path& output) {
    const auto start = std::chrono::steady_clock::now();
    const RunResult r = RunBinary(DOFC_BINARY, args, kCaseDeadline, kAddressSpaceBytes);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    slowest_s_ = std::max(slowest_s_, seconds);
    // 4: `dofc simulate` stopped by the plant interlock (a mutated design that diverges).
    const bool clean = r.exit_code == 0 || r.exit_code == 2 || r.exit_code == 3 ||
                       (r.exit_code == 4 && args.front() == "simulate");
    ++exits_[clean ? r.exit_code : 1];
    std::string command = "dofc";
    for (const auto& a : args) command += " " + a;
    const std::string context = "case " + label + " (DOFC_FUZZ_SEED=" + std::to_string(BaseSeed()) +
                                ", case seed " + std::to_string(seed) + ")\n$ " + command +
                                "\n--- input " + input.string() + ":\n" + Printable(text) + "\n";
    ASSERT_FALSE(r.timed_out) << "hang\n" << context << r;
    ASSERT_TRUE(clean) << "expected exit 0, 2 or 3, or 4 from simulate (a signal is 128 + its "
                          "number)\n"
        << context << r;
    if (r.exit_code == 2) {
      EXPECT_EQ(r.out, "") << "stdout must stay empty on bad input\n" << context << r;
      EXPECT_THAT(LastLine(r.err), ::testing::HasSubstr(input.string()))
          << "the last stderr line must name the input file\n"
          << context << r;
    }
    if (!output.empty()) {
      if (r.exit_code == 0 || r.exit_code == 4) {  // 4: complete up to the interlock's trip
        const std::string csv = Slurp(output);
        EXPECT_TRUE(!csv.empty() && csv.back() == '\n') << "incomplete output\n" << context;
      } else {
        EXPECT_FALSE(fs::exists(output)) << "half-written output\n" << context << r;
      }
    }
  }

  void PrintSummary(const char* what) const {
    std::cout << what << ": exit 0: " << exits_[0] << ", exit 2: " << exits_[2]
              << ", exit 3: " << exits_[3] << ", other: " << exits_[1] << "; slowest case "
              << slowest_s_ << " s\n";
  }

  fs::path dir_;
  std::array<int, 4> exits_{};
  double slowest_s_ = 0.0;
};

class ScenarioFuzz : public FuzzTest {};
class MatrixMarketFuzz : public FuzzTest {};

std::vector<std::pair<std::string, std::string>> ScenarioBases() {
  std::vector<std::pair<std::string, std::string>> bases;
  for (const auto& entry : fs::directory_iterator(DOFC_SOURCE_DIR "/deploy/scenarios")) {
    if (entry.path().extension() == ".pbtxt") {
      bases.emplace_back(entry.path().filename().string(), Slurp(entry.path()));
    }
  }
  std::sort(bases.begin(), bases.end());  // directory order is not stable across machines
  bases.emplace_back("rich.pbtxt", kRichScenario);
  bases.emplace_back("jitter.pbtxt", kJitterScenario);
  return bases;
}

// Mutated scenarios, alternately designed and simulated (--duration 0.5 keeps the simulation
// short; the scenario's own run is still checked). A quarter of the cases point the scenario at
// Matrix Market files instead of the chain, so that the file errors go through the scenario too.
TEST_P(ScenarioFuzz, MutatedScenariosAreRefusedOrRunCleanly) {
  const auto bases = ScenarioBases();
  ASSERT_GE(bases.size(), 9u);
  const int shard = GetParam();
  for (int c = 0; c < kScenarioCasesPerShard; ++c) {
    const uint64_t seed = BaseSeed() * 1'000'003 + static_cast<uint64_t>(shard * 1000 + c);
    Mutator m(seed);
    const auto& [name, text] = bases[m.Below(bases.size())];
    const std::string label = std::to_string(shard) + "." + std::to_string(c) + " " + name;
    const fs::path d = CaseDir(std::to_string(c));
    const std::string mutated = m.Mutate(text);
    const fs::path scenario = d / "s.pbtxt";
    Write(scenario, mutated);
    const fs::path out = d / "out" / "trajectory.csv";
    fs::create_directories(out.parent_path());
    if (c % 2 == 0) {
      RunCase(label, seed, {"design", scenario.string()}, scenario, mutated, "");
    } else {
      RunCase(label, seed,
              {"simulate", scenario.string(), "--out", out.string(), "--duration", "0.5"}, scenario,
              mutated, out);
    }
    if (HasFatalFailure()) return;
  }
  PrintSummary("scenarios");
}

INSTANTIATE_TEST_SUITE_P(Shards, ScenarioFuzz, ::testing::Range(0, kScenarioShards));

// Mutated M.mtx or K.mtx for `dofc design --mass --stiffness`, plus the files that used to
// crash or exhaust memory (/dev/zero, no newline, binary, huge size lines, no entries).
TEST_P(MatrixMarketFuzz, MutatedMatrixFilesAreRefusedOrDesigned) {
  const int shard = GetParam();
  std::vector<std::pair<std::string, std::string>> fixed = {
      {"empty", ""},
      {"no-newline", std::string(3 << 20, '1')},
      {"binary", std::string("\x7f"
                             "ELF\x02\x01\x01\0\0\0\0\0\0\0\0\0\x03\0>\0",
                             20)},
      {"huge-size",
       "%%MatrixMarket matrix coordinate real symmetric\n1000000000 1000000000 1\n"
       "1 1 1\n"},
      {"huge-count", "%%MatrixMarket matrix coordinate real general\n4 4 2147483647\n1 1 1\n"},
      {"all-zero", "%%MatrixMarket matrix coordinate real symmetric\n4 4 2\n1 1 0\n4 4 0\n"},
      {"no-entries", "%%MatrixMarket matrix coordinate real symmetric\n4 4 0\n"},
  };
  for (int c = 0; c < kMatrixCasesPerShard; ++c) {
    const uint64_t seed = BaseSeed() * 2'000'003 + static_cast<uint64_t>(shard * 1000 + c);
    Mutator m(seed);
    const bool mutate_mass = m.Below(2) == 0;
    const fs::path d = CaseDir(std::to_string(c));
    const fs::path mass = d / "M.mtx";
    const fs::path stiffness = d / "K.mtx";
    std::string mutated;
    std::string label = std::to_string(shard) + "." + std::to_string(c);
    fs::path input = mutate_mass ? mass : stiffness;
    // Shard 0 starts with the fixed files, then /dev/zero.
    const auto special = static_cast<size_t>(c);
    if (shard == 0 && special <= fixed.size()) {
      if (special == fixed.size()) {
        input = "/dev/zero";
        label += " /dev/zero";
      } else {
        mutated = fixed[special].second;
        label += " " + fixed[special].first;
      }
    } else {
      mutated = m.Mutate(mutate_mass ? kMass : kStiffness);
    }
    Write(mass, mutate_mass ? mutated : kMass);
    Write(stiffness, mutate_mass ? kStiffness : mutated);
    const fs::path mass_arg = input == "/dev/zero" && mutate_mass ? input : mass;
    const fs::path stiffness_arg = input == "/dev/zero" && !mutate_mass ? input : stiffness;
    std::vector<std::string> args;
    if (c % 4 == 3) {
      // Through a scenario: the message names the scenario entry and the matrix file.
      const fs::path scenario = d / "s.pbtxt";
      Write(scenario, "structure {\n  matrix_market { mass: \"" + mass_arg.string() +
                          "\" stiffness: \"" + stiffness_arg.string() +
                          "\" }\n  modal_damping: 0.01\n}\npairs { stations: [2, 3] }\n"
                          "design { added_damping: [0.05, 0.05] }\n");
      args = {"design", scenario.string(), "--json"};
    } else {
      args = {"design",          "--mass", mass_arg.string(), "--stiffness", stiffness_arg.string(),
              "--modal-damping", "0.01",   "--stations",      "2,3",         "--added-damping",
              "0.05,0.05",       "--json"};
    }
    RunCase(label, seed, args, input, mutated, "");
    if (HasFatalFailure()) return;
  }
  PrintSummary("matrix market");
}

INSTANTIATE_TEST_SUITE_P(Shards, MatrixMarketFuzz, ::testing::Range(0, kMatrixShards));

}  // namespace
