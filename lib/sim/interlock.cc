#include "sim/interlock.hpp"

#include <fmt/format.h>

#include <cmath>

namespace dofc::sim {

const char* TripKindName(TripKind kind) {
  switch (kind) {
    case TripKind::kNone:
      return "none";
    case TripKind::kNonFiniteForce:
      return "non_finite_force";
    case TripKind::kForceLimit:
      return "force_limit";
    case TripKind::kNonFiniteState:
      return "non_finite_state";
    case TripKind::kEnergy:
      return "energy_limit";
  }
  return "none";
}

std::string Trip::Reason() const {
  switch (kind) {
    case TripKind::kNone:
      return "no trip";
    case TripKind::kNonFiniteForce:
      return fmt::format("non-finite commanded force {} of pair {} at step {}", value, pair + 1,
                         step);
    case TripKind::kForceLimit:
      return fmt::format("commanded force {:.6g} N of pair {} beyond safety.max_force = {:.6g} N "
                         "at step {}",
                         value, pair + 1, limit, step);
    case TripKind::kNonFiniteState:
      return fmt::format("non-finite plant state at step {}", step);
    case TripKind::kEnergy:
      return fmt::format("energy {:.6g} > safety.max_energy_ratio x E(0) = {:.6g} at step {}",
                         value, limit, step);
  }
  return "?";
}

Interlock::Interlock(InterlockLimits limits, double initial_energy)
    : limits_(limits), initial_energy_(initial_energy) {}

bool Interlock::CheckCommand(int64_t step, const Eigen::VectorXd& force) {
  if (tripped()) return false;
  for (Eigen::Index i = 0; i < force.size(); ++i) {
    const double f = force(i);
    if (!std::isfinite(f)) {
      trip_ = {TripKind::kNonFiniteForce, step, i, f, 0.0};
      return false;
    }
    if (limits_.max_force_n > 0.0 && std::abs(f) > limits_.max_force_n) {
      trip_ = {TripKind::kForceLimit, step, i, f, limits_.max_force_n};
      return false;
    }
  }
  return true;
}

bool Interlock::CheckState(int64_t step, const Eigen::VectorXd& state, double energy) {
  if (tripped()) return false;
  if (!std::isfinite(energy) || !state.allFinite()) {
    trip_ = {TripKind::kNonFiniteState, step, -1, energy, 0.0};
    return false;
  }
  if (limits_.max_energy_ratio > 0.0 && initial_energy_ > 0.0) {
    const double limit = limits_.max_energy_ratio * initial_energy_;
    if (energy > limit) {
      trip_ = {TripKind::kEnergy, step, -1, energy, limit};
      return false;
    }
  }
  return true;
}

}  // namespace dofc::sim
