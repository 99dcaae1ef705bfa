#include "model/input_checks.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <limits>
#include <string>

#include "model/input_error.hpp"

namespace dofc::model {
namespace {

using ::testing::HasSubstr;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

template <typename F>
std::string ErrorOf(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

const Origin kRun{"s.pbtxt:7", "run.rate_hz"};

TEST(InputChecks, RateMustBeFinitePositiveAndAtMostTheLimit) {
  EXPECT_EQ(CheckRateHz(100.0, kRun), 100.0);
  EXPECT_EQ(CheckRateHz(kMaxRateHz, kRun), kMaxRateHz);
  EXPECT_EQ(ErrorOf([] { CheckRateHz(-1.0, kRun); }),
            "s.pbtxt:7: run.rate_hz = -1: expected a finite loop rate in (0, 100000] Hz");
  EXPECT_THAT(ErrorOf([] { CheckRateHz(kNan, kRun); }), HasSubstr("run.rate_hz = nan: expected"));
  EXPECT_THAT(ErrorOf([] { CheckRateHz(0.0, kRun); }), HasSubstr("= 0: expected"));
  EXPECT_THAT(ErrorOf([] { CheckRateHz(1e6, kRun); }), HasSubstr("= 1000000: expected"));
}

TEST(InputChecks, DurationMustBeFiniteAndPositive) {
  const Origin o{"Command line", "--duration"};
  EXPECT_EQ(CheckDurationS(30.0, o), 30.0);
  EXPECT_EQ(ErrorOf([&] { CheckDurationS(kInf, o); }),
            "Command line: --duration = inf: expected a finite run duration > 0 s");
  EXPECT_THAT(ErrorOf([&] { CheckDurationS(-2.0, o); }), HasSubstr("--duration = -2"));
}

TEST(InputChecks, StepsOfTheRunAreCountedInDoubleAndBounded) {
  const Origin o{"s.pbtxt:9", "run"};
  EXPECT_EQ(CheckRunSteps(100.0, 30.0, o), 3000);
  // 1e308 s at 100 Hz overflows any integer; before the check it was printed as INT64_MIN.
  EXPECT_EQ(ErrorOf([&] { CheckRunSteps(100.0, 1e308, o); }),
            "s.pbtxt:9: run: duration 1e+308 s at 100 Hz is inf steps, expected 1 to 10000000 "
            "steps; shorten the run or lower the rate");
  EXPECT_THAT(ErrorOf([&] { CheckRunSteps(1e-300, 30.0, o); }),
              HasSubstr("is 0 steps, expected 1 to 10000000 steps; run for at least one period"));
}

TEST(InputChecks, NonNegativeValuesWithAndWithoutBound) {
  const Origin o{"Command line", "--sensor-lag"};
  EXPECT_EQ(CheckNonNegative(0.0, o, "1/s"), 0.0);
  EXPECT_EQ(ErrorOf([&] { CheckNonNegative(kNan, o, "1/s"); }),
            "Command line: --sensor-lag = nan: expected a finite value >= 0 1/s");
  EXPECT_EQ(ErrorOf([&] { CheckNonNegative(0.0, o, "", 10.0, /*strict=*/true); }),
            "Command line: --sensor-lag = 0: expected a finite value in (0, 10]");
  EXPECT_THAT(ErrorOf([&] { CheckNonNegative(11.0, o, "s", 10.0); }),
              HasSubstr("expected a finite value in [0, 10] s"));
}

TEST(InputChecks, PairMassIsBoundedByTheStructure) {
  const Origin o{"s.pbtxt:4", "pairs.mass"};
  EXPECT_EQ(CheckPairMassKg(0.1, 10.0, o), 0.1);
  EXPECT_EQ(ErrorOf([&] { CheckPairMassKg(-1.0, 10.0, o); }),
            "s.pbtxt:4: pairs.mass = -1: expected a finite value >= 0 kg");
  EXPECT_EQ(ErrorOf([&] { CheckPairMassKg(1e300, 10.0, o); }),
            "s.pbtxt:4: pairs.mass = 1e+300: expected at most 1000 x the structure's total mass "
            "10 kg; an S/A pair heavier than that is a unit mistake; give the pair mass in kg");
}

TEST(InputChecks, DelaysAreFiniteAndWithinTheRun) {
  const Origin o{"s.pbtxt:12", "network.rule[0].delay_ms"};
  EXPECT_EQ(CheckDelayMs(150.0, 30.0, o), 150.0);
  EXPECT_EQ(CheckDelayMs(30000.0, 30.0, o), 30000.0);
  EXPECT_EQ(ErrorOf([&] { CheckDelayMs(1e308, 30.0, o); }),
            "s.pbtxt:12: network.rule[0].delay_ms = 1e+308: expected a delay no longer than the "
            "run (30000 ms); a delay longer than the run delivers nothing; use loss: 1 to cut a "
            "link");
  EXPECT_THAT(ErrorOf([&] { CheckDelayMs(kInf, 30.0, o); }), HasSubstr("= inf: expected a finite"));
  EXPECT_THAT(ErrorOf([&] {
                CheckRunTimeS(-1.0, {"s.pbtxt:3", "network.rule[0].start_s"});
              }),
              HasSubstr("s.pbtxt:3: network.rule[0].start_s = -1: expected a finite value >= 0 s"));
}

}  // namespace
}  // namespace dofc::model
