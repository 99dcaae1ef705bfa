#pragma once

#include <string>

#include "testbed/node_common.hpp"
#include "testbed/step_schedule.hpp"

namespace dofc::nodes {

struct PlantNodeOptions {
  JoinOptions join;
  std::string scenario;        ///< Empty: the embedded Ex. 2.1.
  std::string mode;            ///< "lockstep" | "realtime" | "" (scenario's).
  double rate_hz = 0.0;        ///< <= 0: scenario's.
  double duration_s = 0.0;     ///< <= 0: scenario's.
  std::string out_dir = ".";   ///< trajectory.csv and plant.json go here.
  /// Actuator watchdog: a station whose last command is older than this [s] gets zero force.
  /// Lockstep: how long the plant waits for a command of step k before zeroing it. Default 0.5.
  double watchdog_s = 0.5;
  /// Realtime: commands of step k are collected until this fraction of the period. Default 0.5.
  double deadline_fraction = 0.5;
  double start_timeout_s = 60.0;  ///< Wait for every pair and the coordinator to be ready.
  /// Data-age discipline: a command computed from data older than this many steps (k minus its
  /// sample_step) is not applied (zero force). Default 100.
  int max_age_steps = 100;
  /// Command limit [N]: a command with |force| above it is refused (counted, zero force for
  /// the step if nothing else arrives); at least the actuator's saturation when one is modelled.
  /// Default 1e6.
  double max_force_n = 1e6;
  bool expect_recorder = false;  ///< Also wait for the recorder's READY before step 0.
  /// Realtime: what a step a whole period late does to the schedule (StepSchedule::Policy).
  StepSchedule::Policy schedule = StepSchedule::Policy::kCatchUp;
};

/// The plant emulator: integrates the structure exactly (ZOH, DiscretePlant), publishes one
/// SensorSample per station and a PlantState per step, applies the pairs' commands.
int RunPlantNode(const PlantNodeOptions& options);

}  // namespace dofc::nodes
