// trajectory.csv round trip: what WriteCsv writes, ReadCsv reads back bit for bit.
#include "testbed/run_model.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <stdlib.h>

#include <Eigen/Cholesky>
#include <bit>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <string>

#include "model/input_error.hpp"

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
    EXPECT_EQ(std::string(e.what()), "trajectory: " + Path("bad.csv") + ":3: 'x' is not a number");
  }
  std::ofstream(Path("overflow.csv")) << "step,time_s,energy_J\n0,0,1e999\n";
  EXPECT_THROW(Trajectory::ReadCsv(Path("overflow.csv")), std::runtime_error);
}

// Physical initial conditions end to end (issue 18): scenario -> plant initial state; the
// displacement at a DOF comes back from the modal state through the mode shapes.
class PhysicalInitialScenario : public TrajectoryCsv {
 protected:
  std::string Write(const std::string& boundary, const std::string& initial) {
    const std::string path = Path("s.pbtxt");
    std::ofstream(path) << "name: \"phys\"\n"
                           "structure {\n"
                           "  chain { dof: 10 masses: [1, 1, 1, 1, 1, 2, 2, 2, 2, 2] springs: [10] "
                           "boundary: "
                        << boundary
                        << " }\n"
                           "  modal_damping: 0.005\n"
                           "}\n"
                           "pairs { stations: [2, 9] mass: 0.3 }\n"
                           "design { rate_diag: [0.5, 0.5] displacement_diag: [0.2, 0.2] }\n"
                        << initial << "\nrun { mode: LOCKSTEP rate_hz: 100 duration_s: 1 }\n";
    return path;
  }
};

TEST_F(PhysicalInitialScenario, TipDisplacementIsThePlantsInitialState) {
  const RunModel m =
      LoadRunModel(Write("FIXED_FREE",
                         "initial { displacement { dof: 10 value: 0.01 } velocity { dof: 4 "
                         "value: -0.2 } }"),
                   "", 0, 0);
  ASSERT_EQ(m.design.basis.count(), 10);
  const sim::PlantStateSpace plant =
      sim::BuildPlant(m.problem.structure, m.design.basis, m.design.stations, m.plant_options);
  const Eigen::VectorXd u = sim::PhysicalDisplacement(m.design.basis, plant, m.initial_state);
  const Eigen::VectorXd v = m.design.basis.phi * m.initial_state.segment(10, 10);
  for (Eigen::Index i = 0; i < 10; ++i) {
    EXPECT_NEAR(u(i), i == 9 ? 0.01 : 0.0, 1e-13) << "DOF " << i + 1;
    EXPECT_NEAR(v(i), i == 3 ? -0.2 : 0.0, 1e-13) << "DOF " << i + 1;
  }
  // The plant the testbed flies starts there too.
  const sim::DiscretePlant p = m.MakePlant();
  EXPECT_LT((p.state() - m.initial_state).norm(), 1e-15);
}

TEST_F(PhysicalInitialScenario, ReleasedFromTheStaticDeflection) {
  const RunModel m =
      LoadRunModel(Write("FIXED_FIXED", "initial { static_load { dof: 5 force: 5 } }"), "", 0, 0);
  const sim::PlantStateSpace plant =
      sim::BuildPlant(m.problem.structure, m.design.basis, m.design.stations, m.plant_options);
  Eigen::VectorXd f = Eigen::VectorXd::Zero(10);
  f(4) = 5.0;
  const Eigen::VectorXd expected = Eigen::MatrixXd(m.problem.structure.stiffness).ldlt().solve(f);
  const Eigen::VectorXd u = sim::PhysicalDisplacement(m.design.basis, plant, m.initial_state);
  EXPECT_LT((u - expected).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(m.initial_state.segment(10, 10).norm(), 0.0);
}

TEST_F(PhysicalInitialScenario, BadEntriesNameTheField) {
  try {
    LoadRunModel(Write("FIXED_FIXED", "initial { displacement { dof: 11 value: 0.01 } }"), "", 0,
                 0);
    ADD_FAILURE() << "no error";
  } catch (const model::InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("initial.displacement[1].dof = 11 is out of range 1..10"));
  }
  try {
    LoadRunModel(Write("FREE_FREE", "initial { static_load { dof: 3 force: 5 } }"), "", 0, 0);
    ADD_FAILURE() << "no error";
  } catch (const model::InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("initial.static_load"));
    EXPECT_THAT(e.what(), HasSubstr("rigid-body mode 1"));
  }
}

// run.plant_threads: the Newmark plant's thread count, checked where it is read.
class RunScenario : public TrajectoryCsv {};  // a temp dir for the scenario file

TEST_F(RunScenario, PlantThreadsAreTheNewmarkPlantsAndCheckedWithTheirLine) {
  auto write = [&](const std::string& run) {
    const std::string path = Path("threads.pbtxt");
    std::ofstream(path) << "name: \"threads\"\n"
                           "structure {\n"
                           "  chain { dof: 20 masses: [1] springs: [10] boundary: FIXED_FIXED }\n"
                           "  rayleigh { alpha: 0.01 beta: 0 }\n"
                           "}\n"
                           "pairs { stations: [3, 17] }\n"
                           "design { rate_diag: [0.5, 0.5] displacement_diag: [0.2, 0.2] }\n"
                        << run << "\n";
    return path;
  };
  EXPECT_EQ(LoadRunModel(write("run { integrator: NEWMARK }"), "", 0, 0).plant_threads, 1);
  const RunModel m = LoadRunModel(write("run { integrator: NEWMARK plant_threads: 2 }"), "", 0, 0);
  EXPECT_EQ(m.plant_threads, 2);
  for (const std::string run : {"run { integrator: NEWMARK\n  plant_threads: 17 }",
                                "run { integrator: NEWMARK\n  plant_threads: -1 }",
                                "run { integrator: EXACT\n  plant_threads: 2 }"}) {
    SCOPED_TRACE(run);
    try {
      LoadRunModel(write(run), "", 0, 0);
      ADD_FAILURE() << "no error";
    } catch (const model::InputError& e) {
      EXPECT_THAT(e.what(), HasSubstr("threads.pbtxt:9"));
      EXPECT_THAT(e.what(), HasSubstr("run.plant_threads = "));
      EXPECT_THAT(e.what(), HasSubstr("expected 1..16 with run { integrator: NEWMARK }"));
    }
  }
}

}  // namespace
}  // namespace dofc::nodes
