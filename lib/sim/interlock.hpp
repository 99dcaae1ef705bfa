#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>

namespace dofc::sim {

/// Limits of the plant interlock (scenario `safety { }`).
struct InterlockLimits {
  /// Trip when the modal energy (thesis eq. 2.66) exceeds this multiple of E(0). Checked only
  /// when E(0) > 0; <= 0 disables the check. Default 100.
  double max_energy_ratio = 100.0;
  /// Trip when a commanded force exceeds this in magnitude [N]; 0 = no limit. Default 0.
  double max_force_n = 0.0;
};

/// What tripped the interlock.
enum class TripKind { kNone, kNonFiniteForce, kForceLimit, kNonFiniteState, kEnergy };

/// "non_finite_force", "force_limit", "non_finite_state", "energy_limit" ("none").
const char* TripKindName(TripKind kind);

/// The first trip of a run.
struct Trip {
  TripKind kind = TripKind::kNone;
  int64_t step = -1;        ///< The step whose command or whose resulting state tripped.
  Eigen::Index pair = -1;   ///< Index (0-based, station order) of the offending pair, or -1.
  double value = 0.0;       ///< The offending force [N] or energy.
  double limit = 0.0;       ///< The limit it broke.
  /// One line, e.g. "energy 131.3 > 100 x E(0) = 100 at step 512".
  std::string Reason() const;
};

/// The plant's per-step safety check (ros2_control style: never throws, never allocates on the
/// cycle path; it only answers). The plant checks the commands of step k before it applies
/// them, and the state it reaches after the step; once tripped it stays tripped.
class Interlock {
 public:
  /// @param initial_energy E(0) of the run (>= 0).
  Interlock(InterlockLimits limits, double initial_energy);

  /// Checks the commands of step `step` (n forces [N]). Returns false (and trips) on a
  /// non-finite force or one beyond max_force_n.
  bool CheckCommand(int64_t step, const Eigen::VectorXd& force);

  /// Checks the plant state reached by step `step` and its energy. Returns false (and trips) on
  /// a non-finite state or energy, or energy above max_energy_ratio x E(0).
  bool CheckState(int64_t step, const Eigen::VectorXd& state, double energy);

  bool tripped() const { return trip_.kind != TripKind::kNone; }
  const Trip& trip() const { return trip_; }
  const InterlockLimits& limits() const { return limits_; }
  double initial_energy() const { return initial_energy_; }

 private:
  InterlockLimits limits_;
  double initial_energy_;
  Trip trip_;
};

}  // namespace dofc::sim
