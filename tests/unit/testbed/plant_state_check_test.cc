// The plant loop's interlock check of the state each step produced, and what a run's end makes
// of its exit code and final status, on a plant that only holds a state (no DDS).
#include "testbed/plant_state_check.hpp"

#include <gtest/gtest.h>

#include <limits>

#include "design/design_command.hpp"
#include "sim/plant_state_space.hpp"
#include "testbed/plant_loop.hpp"

namespace dofc::nodes {
namespace {

// One mode whose state (displacement, velocity) the test sets.
class HeldPlant : public LivePlant {
 public:
  void Outputs(Eigen::VectorXd& rate, Eigen::VectorXd& displacement) const override {
    rate = state.tail(1);
    displacement = state.head(1);
  }
  int Step(const Eigen::VectorXd&) override { return 0; }
  Eigen::VectorXd ModalState() const override { return state; }
  Eigen::Index modes() const override { return 1; }
  const char* integrator() const override { return "held"; }

  Eigen::VectorXd state = Eigen::Vector2d(1.0, 0.0);
};

const Eigen::VectorXd kOmega = Eigen::Vector2d(2.0, 5.0);  // more modes than the plant's

TEST(PlantStateCheck, StartsFromThePlantsStateAndTakesEachFiniteStateWithinTheLimit) {
  HeldPlant plant;
  PlantStateCheck check(plant, kOmega, {.max_energy_ratio = 10.0});
  EXPECT_EQ(check.omega().size(), 1);
  EXPECT_EQ(check.x(), plant.state);
  const double e0 = sim::ModalEnergy(kOmega.head(1), plant.state);
  EXPECT_GT(e0, 0.0);
  EXPECT_EQ(check.energy(), e0);
  EXPECT_EQ(check.interlock().initial_energy(), e0);
  EXPECT_FALSE(check.pending());
  check.Stepped();
  EXPECT_TRUE(check.pending());
  plant.state = Eigen::Vector2d(0.5, 1.0);
  int64_t at = 7;
  EXPECT_TRUE(check.Check(at));
  EXPECT_EQ(at, 7);
  EXPECT_FALSE(check.pending());
  EXPECT_EQ(check.x(), plant.state);
  EXPECT_EQ(check.energy(), sim::ModalEnergy(kOmega.head(1), plant.state));
  EXPECT_FALSE(check.final_row_written());
}

TEST(PlantStateCheck, AnEnergyTripKeepsTheStateOverTheLimitAsTheLastRowStillToWrite) {
  HeldPlant plant;
  PlantStateCheck check(plant, kOmega, {.max_energy_ratio = 10.0});
  check.Stepped();
  plant.state = Eigen::Vector2d(10.0, 0.0);  // 100 x E(0)
  int64_t at = 12;
  EXPECT_FALSE(check.Check(at));
  EXPECT_EQ(at, 12);
  EXPECT_EQ(check.x(), plant.state);
  EXPECT_EQ(check.energy(), sim::ModalEnergy(kOmega.head(1), plant.state));
  EXPECT_FALSE(check.final_row_written());
  EXPECT_EQ(check.interlock().trip().kind, sim::TripKind::kEnergy);
  EXPECT_EQ(check.interlock().trip().step, 12);
}

TEST(PlantStateCheck, AStateThatIsNotFiniteIsNotTakenAndItsStepGoesBackByOne) {
  HeldPlant plant;
  PlantStateCheck check(plant, kOmega, {.max_energy_ratio = 10.0});
  const Eigen::VectorXd before = plant.state;
  const double e_before = check.energy();
  check.Stepped();
  plant.state = Eigen::Vector2d(std::numeric_limits<double>::quiet_NaN(), 0.0);
  int64_t at = 30;
  EXPECT_FALSE(check.Check(at));
  EXPECT_EQ(at, 29);  // the last finite state is row 29, already written
  EXPECT_EQ(check.x(), before);
  EXPECT_EQ(check.energy(), e_before);
  EXPECT_TRUE(check.final_row_written());
  EXPECT_EQ(check.interlock().trip().kind, sim::TripKind::kNonFiniteState);
}

TEST(PlantStateCheck, CommandsAreCheckedAgainstTheForceLimit) {
  HeldPlant plant;
  PlantStateCheck check(plant, kOmega, {.max_energy_ratio = 10.0, .max_force_n = 2.0});
  EXPECT_TRUE(check.CheckCommand(0, Eigen::Vector2d(1.0, -2.0)));
  EXPECT_FALSE(check.interlock().tripped());
  EXPECT_FALSE(check.CheckCommand(1, Eigen::Vector2d(1.0, -3.0)));
  EXPECT_EQ(check.interlock().trip().kind, sim::TripKind::kForceLimit);
  EXPECT_FALSE(check.final_row_written());  // the loop writes the zero-force row itself
  check.MarkFinalRowWritten();
  EXPECT_TRUE(check.final_row_written());
}

TEST(PlantOutcome, ATripWinsOverAFullDiskWhichWinsOverAnInterruption) {
  EXPECT_EQ((PlantOutcome{}.ExitCode()), kExitOk);
  EXPECT_STREQ((PlantOutcome{}.DoneDetail()), "finished");
  EXPECT_EQ((PlantOutcome{.interrupted = true}.ExitCode()), kExitSigint);
  EXPECT_STREQ((PlantOutcome{.interrupted = true}.DoneDetail()), "interrupted");
  const PlantOutcome disk{.disk_full = true, .interrupted = true};
  EXPECT_EQ(disk.ExitCode(), kExitFailure);
  EXPECT_STREQ(disk.DoneDetail(), "interrupted: disk full");
  EXPECT_EQ((PlantOutcome{.tripped = true, .disk_full = true}.ExitCode()), kExitInterlocked);
}

}  // namespace
}  // namespace dofc::nodes
