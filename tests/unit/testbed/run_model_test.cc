// trajectory.csv round trip: what WriteCsv writes, ReadCsv reads back bit for bit.
#include "testbed/run_model.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <stdlib.h>

#include <bit>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <string>

namespace dofc::nodes {
namespace {

using ::testing::HasSubstr;

class TrajectoryCsv : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (std::filesystem::temp_directory_path() / "dofc_traj_XXXXXX").string();
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  std::filesystem::path dir_;
};

// A pair mass of 1e300 made the states subnormal; std::stod throws out_of_range on those, and
// the launcher died with "dofc: failed: stod" and no report.
TEST_F(TrajectoryCsv, EveryDoubleRoundTripsSubnormalsIncluded) {
  using limits = std::numeric_limits<double>;
  Trajectory t;
  t.modes = 2;
  t.pairs = 1;
  const double values[] = {limits::denorm_min(),
                           -limits::denorm_min(),
                           1e-310,
                           limits::min(),
                           -0.0,
                           limits::max(),
                           -limits::lowest(),
                           1.0 / 3.0,
                           limits::infinity(),
                           -limits::infinity()};
  int64_t step = 0;
  for (double v : values) {
    t.rows.insert(t.rows.end(),
                  {static_cast<double>(step), 0.01 * static_cast<double>(step), v, v, -v, v, v, v});
    ++step;
  }
  ASSERT_EQ(t.count(), 10u);
  t.WriteCsv(Path("trajectory.csv"));
  const Trajectory back = Trajectory::ReadCsv(Path("trajectory.csv"));
  EXPECT_EQ(back.modes, 2);
  EXPECT_EQ(back.pairs, 1);
  ASSERT_EQ(back.rows.size(), t.rows.size());
  for (size_t i = 0; i < t.rows.size(); ++i) {
    EXPECT_EQ(std::bit_cast<uint64_t>(back.rows[i]), std::bit_cast<uint64_t>(t.rows[i]))
        << "entry " << i << ": wrote " << t.rows[i] << ", read " << back.rows[i];
  }
}

TEST_F(TrajectoryCsv, ACellThatIsNotANumberNamesTheFileAndLine) {
  std::ofstream(Path("bad.csv")) << "step,time_s,energy,x1,v1,u1\n0,0,1,1,1,1\n1,0.01,1,x,1,1\n";
  try {
    Trajectory::ReadCsv(Path("bad.csv"));
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), "Trajectory: " + Path("bad.csv") + ":3: 'x' is not a number");
  }
  std::ofstream(Path("overflow.csv")) << "step,time_s,energy\n0,0,1e999\n";
  EXPECT_THROW(Trajectory::ReadCsv(Path("overflow.csv")), std::runtime_error);
}

}  // namespace
}  // namespace dofc::nodes
