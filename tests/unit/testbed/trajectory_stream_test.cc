// trajectory.csv as a stream (issue 20): whole rows only, whatever stops the writing (a size cap,
// a full disk, a kill), read back in constant memory; the report's digest keeps every series'
// extremes of a long run.
#include "testbed/trajectory_stream.hpp"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "testbed/trajectory_digest.hpp"
#include "testbed/trajectory_reader.hpp"

namespace dofc::nodes {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::StartsWith;

class TrajectoryStreamTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/dofc-trajstream-XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  static std::string Slurp(const std::string& path) {
    std::ifstream f(path);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  }
  // Appends `rows` rows of 2 modes and 1 pair with seeded values; returns the last status.
  static TrajectoryStream::Status Fill(TrajectoryStream& t, int64_t rows) {
    std::mt19937_64 rng(20);
    std::normal_distribution<double> g;
    Eigen::VectorXd x(4), u(1);
    TrajectoryStream::Status s = TrajectoryStream::Status::kOk;
    for (int64_t k = 0; k < rows; ++k) {
      for (int i = 0; i < 4; ++i) x(i) = g(rng);
      u(0) = g(rng);
      s = t.Append(k, 0.001 * static_cast<double>(k), x.squaredNorm(), x, u);
    }
    return s;
  }
  fs::path dir_;
};

TEST_F(TrajectoryStreamTest, TheHeaderNamesEveryColumnWithItsUnit) {
  EXPECT_EQ(TrajectoryStream::Header(2, 1),
            "step,time_s,energy_J,x1_m_sqrt_kg,x2_m_sqrt_kg,v1_m_sqrt_kg_per_s,"
            "v2_m_sqrt_kg_per_s,u1_N\n");
  TrajectoryStream t({.path = Path("t.csv"), .modes = 2, .pairs = 1, .block_rows = 7});
  ASSERT_EQ(Fill(t, 100), TrajectoryStream::Status::kOk);
  ASSERT_EQ(t.Finish(), TrajectoryStream::Status::kOk);
  TrajectoryReader in(Path("t.csv"));
  EXPECT_EQ(in.modes(), 2);
  EXPECT_EQ(in.pairs(), 1);
  EXPECT_EQ(in.CountRows(), 100);
  int64_t last = -1;
  EXPECT_EQ(in.ForEachRow([&](int64_t k, std::span<const double> row) {
    EXPECT_EQ(row.size(), 8u);
    EXPECT_EQ(row[0], static_cast<double>(k));
    last = k;
  }),
            100);
  EXPECT_EQ(last, 99);
  EXPECT_EQ(t.Summary().rows, 100);
  EXPECT_EQ(t.Summary().bytes, fs::file_size(Path("t.csv")));
}

TEST_F(TrajectoryStreamTest, ACapEndsTheFileBeforeTheRowThatWouldPassIt) {
  const uint64_t cap = 20'000;
  TrajectoryStream t(
      {.path = Path("t.csv"), .modes = 2, .pairs = 1, .max_bytes = cap, .block_rows = 16});
  EXPECT_EQ(Fill(t, 10'000), TrajectoryStream::Status::kCapped);
  EXPECT_EQ(t.Finish(), TrajectoryStream::Status::kCapped);
  const uint64_t size = fs::file_size(Path("t.csv"));
  EXPECT_LE(size, cap);
  EXPECT_GT(size, cap - TrajectoryStream::MaxRowBytes(2, 1));
  const std::string text = Slurp(Path("t.csv"));
  EXPECT_EQ(text.back(), '\n');
  TrajectoryReader in(Path("t.csv"));
  EXPECT_EQ(in.ForEachRow([](int64_t, std::span<const double>) {}), t.rows());
  EXPECT_EQ(in.partial_rows(), 0);
  EXPECT_THAT(t.error(), HasSubstr("reached its cap of 20000 bytes"));
  EXPECT_EQ(t.Summary().status, "capped");
}

// A real file-size limit (RLIMIT_FSIZE, SIGXFSZ ignored as the nodes do): write() fails with
// EFBIG part-way through a block; the stream cuts the file back to whole rows and says so.
TEST_F(TrajectoryStreamTest, AFullDiskLeavesWholeRowsAndSaysHowMany) {
  const std::string path = Path("t.csv");
  const rlim_t limit = 50'000;
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    close(fds[0]);
    signal(SIGXFSZ, SIG_IGN);
    rlimit rl{limit, limit};
    if (setrlimit(RLIMIT_FSIZE, &rl) != 0) _exit(10);
    int code = 11;
    std::string report;
    {
      TrajectoryStream t({.path = path, .modes = 2, .pairs = 1, .block_rows = 64});
      Fill(t, 10'000);
      const auto s = t.Finish();
      code = s == TrajectoryStream::Status::kDiskFull ? 0 : 12;
      report = std::to_string(t.rows_written()) + "\n" + t.error();
    }
    if (write(fds[1], report.data(), report.size()) < 0) code = 13;
    _exit(code);
  }
  close(fds[1]);
  std::string report;
  char buf[512];
  for (ssize_t n; (n = read(fds[0], buf, sizeof buf)) > 0;)
    report.append(buf, static_cast<size_t>(n));
  close(fds[0]);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status);
  ASSERT_EQ(WEXITSTATUS(status), 0) << report;
  const int64_t rows_written = std::stoll(report.substr(0, report.find('\n')));
  EXPECT_THAT(report, HasSubstr("File too large"));
  EXPECT_THAT(report, HasSubstr(fmt::format("kept the {} whole rows", rows_written)));
  EXPECT_LE(fs::file_size(path), limit);
  const std::string text = Slurp(path);
  ASSERT_FALSE(text.empty());
  EXPECT_EQ(text.back(), '\n');
  TrajectoryReader in(path);
  EXPECT_EQ(in.ForEachRow([](int64_t, std::span<const double>) {}), rows_written);
  EXPECT_EQ(in.partial_rows(), 0);
  EXPECT_GT(rows_written, 100);
}

TEST_F(TrajectoryStreamTest, ACutLastLineIsSkippedAndCounted) {
  std::ofstream(Path("t.csv")) << TrajectoryStream::Header(1, 1) << "0,0,1,1,0,0\n1,0.01,0.9,0.9";
  TrajectoryReader in(Path("t.csv"));
  EXPECT_EQ(in.ForEachRow([](int64_t, std::span<const double>) {}), 1);
  EXPECT_EQ(in.partial_rows(), 1);
  EXPECT_EQ(in.CountRows(), 1);
}

TEST_F(TrajectoryStreamTest, BadInputNamesTheFileAndLine) {
  std::ofstream(Path("short.csv")) << TrajectoryStream::Header(1, 1) << "0,0,1,1,0\n";
  try {
    TrajectoryReader(Path("short.csv")).ForEachRow([](int64_t, std::span<const double>) {});
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()),
              "trajectory: " + Path("short.csv") + ":2: 5 cells, the header has 6");
  }
  std::ofstream(Path("nohead.csv")) << "0,0,1\n";
  try {
    TrajectoryReader r(Path("nohead.csv"));
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), StartsWith("trajectory: " + Path("nohead.csv") +
                                     ":1: expected the header 'step,time_s,energy_J,...'"));
  }
}

// A long run: the figures' series hold each series' extremes per bucket (a one-row spike in a
// force survives), in bounded size; the verdict's profile equals the whole series'.
TEST_F(TrajectoryStreamTest, TheDigestOfALongRunKeepsEveryExtremeInBoundedMemory) {
  const int64_t rows = 3 * TrajectoryDigest::kMaxSeriesRows + 17;
  const int64_t spike = 40'001;
  std::vector<double> energy;
  {
    TrajectoryStream t({.path = Path("t.csv"), .modes = 2, .pairs = 1});
    Eigen::VectorXd x(4), u(1);
    for (int64_t k = 0; k < rows; ++k) {
      const double tk = 0.001 * static_cast<double>(k);
      x << std::exp(-0.1 * tk) * std::cos(3.0 * tk), std::sin(7.0 * tk), 0.0, 0.0;
      u(0) = k == spike ? 1e3 : std::sin(tk);
      energy.push_back(x.squaredNorm());
      ASSERT_EQ(t.Append(k, tk, energy.back(), x, u), TrajectoryStream::Status::kOk);
    }
    ASSERT_EQ(t.Finish(), TrajectoryStream::Status::kOk);
  }
  const TrajectoryDigest d = TrajectoryDigest::Read(Path("t.csv"), true);
  EXPECT_EQ(d.rows, rows);
  EXPECT_TRUE(d.series_decimated);
  const size_t series = 1 + 2 + 1;
  EXPECT_LE(d.time_s.size(), 2 * series * TrajectoryDigest::kSeriesBuckets + 2);
  EXPECT_GT(d.time_s.size(), TrajectoryDigest::kSeriesBuckets);
  ASSERT_EQ(d.force.size(), 1u);
  EXPECT_EQ(*std::max_element(d.force[0].begin(), d.force[0].end()), 1e3);
  EXPECT_EQ(d.time_s.front(), 0.0);
  EXPECT_DOUBLE_EQ(d.time_s.back(), 0.001 * static_cast<double>(rows - 1));
  EXPECT_TRUE(std::is_sorted(d.time_s.begin(), d.time_s.end()));
  EXPECT_EQ(d.identify_rows, TrajectoryDigest::kMaxIdentifyRows);
  EXPECT_EQ(d.states.cols(), TrajectoryDigest::kMaxIdentifyRows);
  EXPECT_EQ(d.forces.cols(), TrajectoryDigest::kMaxIdentifyRows - 1);
  // What the verdict took of the whole energy vector before it was streamed.
  const auto tenth = static_cast<std::ptrdiff_t>(energy.size() / 10);
  const double first = *std::max_element(energy.begin(), energy.begin() + tenth);
  const double last = *std::max_element(energy.end() - tenth, energy.end());
  int64_t above = -1;
  for (size_t k = 0; k < energy.size() && above < 0; ++k) {
    if (energy[k] > 1.01 * first) above = static_cast<int64_t>(k);
  }
  EXPECT_EQ(d.energy.rows, rows);
  EXPECT_EQ(d.energy.first_tenth_peak_j, first);
  EXPECT_EQ(d.energy.last_tenth_peak_j, last);
  EXPECT_EQ(d.energy.first_above_row, above);
  EXPECT_EQ(d.energy.initial_j, energy.front());
  EXPECT_EQ(d.energy.final_j, energy.back());
}

}  // namespace
}  // namespace dofc::nodes
