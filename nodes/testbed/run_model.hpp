#pragma once

#include <memory>
#include <string>
#include <vector>

#include "design/designer.hpp"
#include "scenario/loop_delays.hpp"
#include "scenario/network_loader.hpp"
#include "scenario/scenario_loader.hpp"
#include "sim/discrete_plant.hpp"
#include "sim/interlock.hpp"
#include "testbed/live_plant.hpp"
#include "transport/fault_plan.hpp"

namespace dofc::nodes {

/// How a testbed run is clocked.
enum class ClockMode { kLockstep, kRealtime };

/// What LoadRunModel does with a NEWMARK plant (a CHOLMOD factorisation and M_s phi: ~0.3 s and
/// tens of MB at 100,000 DOF).
enum class PlantCheck {
  kCheck,  ///< Build it once to refuse a model it cannot integrate, then drop it (the launcher).
  kKeep,   ///< The same, and keep it for the first MakeLivePlant (the plant node, simulate).
  kSkip,   ///< Not built (processes that never step the plant: coordinator, report).
};

/// Everything the plant, the coordinator, the launcher and `dofc simulate` derive from one
/// scenario, computed the same way in every process.
struct RunModel {
  design::DesignProblem problem;
  design::DesignResult design;
  ClockMode mode = ClockMode::kLockstep;
  double rate_hz = 100.0;
  double duration_s = 10.0;
  double saturation_n = 0.0;
  sim::PlantOptions plant_options;
  Eigen::VectorXd initial_state;      ///< Of the exact plant below ([q, q', extra states]).
  bool newmark = false;               ///< Integrate with Newmark on the physical model.
  double cubic_ratio = 0.0;           ///< Cubic hardening springs (Thm 2.2), Newmark only.
  int plant_threads = 1;              ///< NewmarkOptions::threads (run.plant_threads).
  scenario::NetworkScenario network;  ///< Fault injection, crashes, data-age limit.
  sim::InterlockLimits safety;        ///< The plant interlock (scenario `safety`).
  /// Cap on trajectory.csv [bytes] (scenario `trajectory { max_size_mb }`); 0: none.
  uint64_t trajectory_max_bytes = 0;
  /// The topics the run's recorder records (scenario `recording { topics }`); empty: all.
  std::vector<std::string> recorded_topics;
  /// Whether the run's recorder records `topic` (recorded_topics empty or naming it).
  bool Records(const std::string& topic) const;
  /// The data-age limit in whole steps at rate_hz.
  int max_age_steps() const;
  int64_t steps() const;
  /// The stations whose measurements the pair at `station` subscribes to: its neighbours in
  /// the design's communication graph (every other pair for "full"), in station order. Every
  /// epoch of the run (degraded ones are redesigned on the same graph) needs no others.
  /// Precondition: `station` carries a pair.
  std::vector<int> ListenTo(int station) const;
  /// The linear plant discretised exactly at rate_hz, in the initial state (the prediction's
  /// model, and the testbed's plant unless `newmark`).
  sim::DiscretePlant MakePlant() const;
  /// The plant the testbed runs, in the initial state. The first call after a load with
  /// PlantCheck::kKeep returns the plant that load built (not built twice).
  std::unique_ptr<LivePlant> MakeLivePlant() const;
  /// The NEWMARK plant LoadRunModel built (kKeep), until MakeLivePlant takes it.
  mutable std::unique_ptr<LivePlant> kept_plant;
};

/// Loads and validates a scenario (file, or the embedded Ex. 2.1 when `path` is empty) and
/// designs the gains. Overrides from flags: mode "", rate 0, duration 0 keep the scenario's;
/// any other rate or duration (NaN, negative, infinite included) is checked like the scenario's
/// own run { rate_hz duration_s } (model/input_checks.hpp).
/// @throws model::InputError before anything is started.
RunModel LoadRunModel(const std::string& path, const std::string& mode, double rate_hz,
                      double duration_s, PlantCheck plant_check = PlantCheck::kCheck);

using scenario::LoopDelays;  // lib/scenario/loop_delays.hpp

/// One row per step: step, time_s, energy, x_1..x_r, v_1..v_r, u_1..u_n (17 significant digits).
struct Trajectory {
  Eigen::Index modes = 0;
  Eigen::Index pairs = 0;
  std::vector<double> rows;  ///< Flattened, (3 + 2 modes + pairs) per row.
  size_t width() const { return static_cast<size_t>(3 + 2 * modes + pairs); }
  size_t count() const { return rows.size() / std::max<size_t>(width(), 1); }
  void Append(int64_t step, double time_s, const Eigen::VectorXd& omega,
              const Eigen::VectorXd& state, const Eigen::VectorXd& force);
  /// The modal states (2 modes x count) for identification.
  Eigen::MatrixXd ModalStates() const;
  /// Every value with 17 significant digits: ReadCsv gets the same doubles back (subnormals,
  /// signed zeros, inf and nan included).
  void WriteCsv(const std::string& path) const;
  /// @throws std::runtime_error naming the file and line of a cell that is not a number.
  static Trajectory ReadCsv(const std::string& path);
};

}  // namespace dofc::nodes
