#include "testbed/plant_state_check.hpp"

#include "sim/plant_state_space.hpp"

namespace dofc::nodes {

PlantStateCheck::PlantStateCheck(const LivePlant& plant, const Eigen::VectorXd& omega_rad_s,
                                 const sim::InterlockLimits& limits)
    : plant_(plant),
      omega_(omega_rad_s.head(plant.modes())),
      x_(plant.ModalState()),
      next_(x_),
      energy_(sim::ModalEnergy(omega_, x_)),
      interlock_(limits, energy_) {}

bool PlantStateCheck::Check(int64_t& at) {
  pending_ = false;
  plant_.ModalStateInto(next_);
  const double next_energy = sim::ModalEnergy(omega_, next_);
  if (!interlock_.CheckState(at, next_, next_energy)) {
    if (interlock_.trip().kind == sim::TripKind::kEnergy) {
      // A finite state over the limit: it is the last row (with zero force).
      x_.swap(next_);
      energy_ = next_energy;
    } else {
      final_row_written_ = true;  // the last finite state is row at - 1, already written
      --at;
    }
    return false;
  }
  x_.swap(next_);
  energy_ = next_energy;
  return true;
}

}  // namespace dofc::nodes
