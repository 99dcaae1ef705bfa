#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "sim/interlock.hpp"
#include "testbed/live_plant.hpp"

namespace dofc::nodes {

/// The plant loop's view of the structure's state through the interlock: the modal state x
/// (displacements then velocities of the first modes) and its energy as last checked, the
/// interlock, whether the state the last step produced still awaits its check, and whether the
/// run's last trajectory row has been written. The state of step k is checked at the start of
/// step k + 1's command window (once its sensor samples are out), so that the check's cost
/// overlaps the pairs' work. Plain logic on a LivePlant, no DDS; never throws except
/// std::bad_alloc (not on the cycle path: the vectors are sized here).
class PlantStateCheck {
 public:
  /// Takes the plant's initial modal state and its energy E(0) as the interlock's reference.
  /// @param plant must outlive this object.
  /// @param omega_rad_s the modes' frequencies [rad/s], at least plant.modes() of them.
  PlantStateCheck(const LivePlant& plant, const Eigen::VectorXd& omega_rad_s,
                  const sim::InterlockLimits& limits);

  /// The interlock's check of the commands `u` [N] of step `k`, before they act.
  bool CheckCommand(int64_t k, const Eigen::VectorXd& u) { return interlock_.CheckCommand(k, u); }

  /// The plant stepped: its new state awaits Check.
  void Stepped() { pending_ = true; }
  bool pending() const { return pending_; }

  /// Checks the state the last step produced (step `at`) and takes it as x. On a trip returns
  /// false and leaves x, the energy, `at` and final_row_written() as a check at the end of that
  /// step would have: an energy trip keeps the finite state over the limit as x (the last row,
  /// with zero force, still to be written); a state that is not finite is not taken, `at` goes
  /// back by one and the last row counts as written (the last finite state is row at - 1).
  bool Check(int64_t& at);

  /// Modal state (displacements, then velocities) [2 x modes].
  const Eigen::VectorXd& x() const { return x_; }
  /// Modal energy of x (thesis eq. 2.66).
  double energy() const { return energy_; }
  /// The frequencies of the plant's modes [rad/s] (plant.modes() of them).
  const Eigen::VectorXd& omega() const { return omega_; }
  const sim::Interlock& interlock() const { return interlock_; }

  bool final_row_written() const { return final_row_written_; }
  void MarkFinalRowWritten() { final_row_written_ = true; }

 private:
  const LivePlant& plant_;
  Eigen::VectorXd omega_;
  Eigen::VectorXd x_, next_;
  double energy_;
  sim::Interlock interlock_;
  bool pending_ = false;
  bool final_row_written_ = false;
};

}  // namespace dofc::nodes
