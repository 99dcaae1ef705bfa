#pragma once

#include <Eigen/SparseCore>
#include <cstdint>
#include <vector>

#include "sim/plant_state_space.hpp"

namespace dofc::sim {

/// Exact zero-order-hold discretisation of a linear plant at a fixed period:
/// x_{k+1} = Ad x_k + Bd u_k with Ad = e^{A T}, Bd = int_0^T e^{A s} ds B (one matrix
/// exponential of the augmented [[A, B], [0, 0]] T). A lockstep run with this plant equals the
/// sampled-data model to rounding.
class DiscretePlant {
 public:
  /// @param period_s sampling period T > 0 [s].
  /// @param saturation_n |u_cmd| limit [N] applied before the hold; 0 = none.
  DiscretePlant(PlantStateSpace plant, double period_s, double saturation_n = 0.0);

  const PlantStateSpace& continuous() const { return plant_; }
  const Eigen::MatrixXd& ad() const { return ad_; }
  const Eigen::MatrixXd& bd() const { return bd_; }
  double period_s() const { return period_s_; }
  Eigen::Index pairs() const { return plant_.pairs; }
  int64_t step() const { return step_; }
  const Eigen::VectorXd& state() const { return x_; }

  /// Sets the state (dim entries) and the step counter.
  void Reset(const Eigen::VectorXd& x, int64_t step = 0);

  /// Measurements at the current step (n each) [m/s], [m].
  void Outputs(Eigen::VectorXd& rate, Eigen::VectorXd& displacement) const;

  /// Advances one period holding `command` (n entries, saturated first). Returns how many
  /// entries were clipped. Does not allocate. Costs one product with Ad: dense, 8 dim^2 bytes
  /// of memory traffic, unless Ad is mostly exact zeros (see sparse_ad()).
  int Step(const Eigen::VectorXd& command);

  /// True when Step multiplies by a compressed copy of Ad: chosen at construction when at
  /// most kSparseAdDensity of Ad's entries are nonzero. Modes without coupling (classical modal
  /// damping, no pair masses, lag or actuator) make e^{AT} 2 x 2 per mode, exactly: the zero
  /// pattern of A survives the exponential, so nnz = 4 r of (2 r)^2 and the step is O(r) instead
  /// of O(r^2) (all 1000 modes of N = 1000: 32 MB of Ad per step otherwise). The product sums
  /// the same nonzero terms in the same column order as the dense one.
  bool sparse_ad() const { return sparse_ad_; }
  static constexpr double kSparseAdDensity = 0.1;

  /// The force applied at the stations at the start of the last step (after saturation and
  /// actuator dynamics), n entries.
  const Eigen::VectorXd& last_force() const { return force_; }

 private:
  PlantStateSpace plant_;
  double period_s_;
  double saturation_n_;
  Eigen::MatrixXd ad_, bd_;
  Eigen::SparseMatrix<double> ad_sparse_;  // Ad's nonzeros when sparse_ad_.
  bool sparse_ad_ = false;
  Eigen::VectorXd x_, next_, held_, force_;
  int64_t step_ = 0;
};

/// Initial plant state from modal displacements/velocities (missing entries 0), or the thesis'
/// step response x_i(0) = omega_1^2 / omega_i^2 (eq. 2.65) when `thesis_step`.
Eigen::VectorXd InitialModalState(const PlantStateSpace& plant, const Eigen::VectorXd& omega_rad_s,
                                  const std::vector<double>& displacement,
                                  const std::vector<double>& velocity, bool thesis_step);

/// A value at one degree of freedom of the physical model (1-based DOF index, as stations are).
struct DofValue {
  int dof = 0;
  double value = 0.0;
};

/// Initial conditions in physical coordinates (scenario `initial { displacement { dof: value: }
/// velocity { ... } static_load { dof: force: } }`): the DOFs not named are 0.
struct PhysicalInitial {
  std::vector<DofValue> displacement;  ///< u(0) [m] (the model's length unit).
  std::vector<DofValue> velocity;      ///< u'(0) [m/s].
  std::vector<DofValue> static_load;   ///< f [N]: released at rest from K u = f.
  bool empty() const { return displacement.empty() && velocity.empty() && static_load.empty(); }
};

/// The modal coordinates (r entries) of a physical field u at the DOFs given: the fit in the
/// plant's mass metric, q = (Phi_r^T M_p Phi_r)^-1 Phi_r^T M_p u with M_p = M + m S^T S (the pair
/// masses m at the stations); without pair masses q = Phi_r^T M u. Phi_r q = u exactly when the
/// plant has every mode (r = N); with fewer, Phi_r q is u's part in those modes.
Eigen::VectorXd ModalCoordinatesOf(const model::Structure& structure,
                                   const modal::ModalBasis& basis, const PlantStateSpace& plant,
                                   const std::vector<int>& stations, double pair_mass_kg,
                                   const std::vector<DofValue>& field);

/// The static deflection under the loads f in modal coordinates, q_i = phi_i^T f / omega_i^2
/// (K q = Phi^T f in the plant's modes).
/// @throws model::InputError if the load has a component on a rigid-body mode (omega_i = 0):
///   a free structure has no static deflection under it.
Eigen::VectorXd StaticDeflectionOf(const modal::ModalBasis& basis, const PlantStateSpace& plant,
                                   const std::vector<DofValue>& loads);

/// InitialModalState plus the physical conditions (added to the modal ones): displacement and
/// static deflection into q, velocity into q'; a lagged rate sensor starts at the true rate.
Eigen::VectorXd InitialPlantState(const PlantStateSpace& plant, const model::Structure& structure,
                                  const modal::ModalBasis& basis, const std::vector<int>& stations,
                                  double pair_mass_kg,
                                  const std::vector<double>& modal_displacement,
                                  const std::vector<double>& modal_velocity, bool thesis_step,
                                  const PhysicalInitial& physical);

/// The physical displacement Phi_r q (N entries) of a plant state x = [q, q', ...].
Eigen::VectorXd PhysicalDisplacement(const modal::ModalBasis& basis, const PlantStateSpace& plant,
                                     const Eigen::VectorXd& x);

/// The DOFC law u = -C1 z1 - C2 z2 with the pair nodes' arithmetic: for each row i,
/// u_i = -(sum_j C1_ij z1_j + sum_j C2_ij z2_j), summed in station order, so an offline loop
/// and a lockstep testbed run agree bit for bit. `u` must have n entries; does not allocate.
void DofcCommand(const Eigen::MatrixXd& c1, const Eigen::MatrixXd& c2, const Eigen::VectorXd& rate,
                 const Eigen::VectorXd& displacement, Eigen::VectorXd& u);

/// Offline run of the sampled-data DOFC loop u_k = -C1 z1_{k-d} - C2 z2_{k-d} (u = 0 before the
/// first delayed sample): the reference a lockstep testbed run must reproduce.
struct LoopRun {
  Eigen::MatrixXd states;    ///< dim x (steps + 1).
  Eigen::MatrixXd commands;  ///< n x steps.
};
LoopRun SimulateSampledLoop(DiscretePlant plant, const Eigen::MatrixXd& c1,
                            const Eigen::MatrixXd& c2, Eigen::Index steps, int delay_steps = 0);

/// One-step matrix of the sampled loop with a delay of `delay_steps` periods, on the state
/// [x_k, c_{k-1}, ..., c_{k-d}] (dim + d n).
Eigen::MatrixXd SampledLoopMatrix(const DiscretePlant& plant, const Eigen::MatrixXd& c1,
                                  const Eigen::MatrixXd& c2, int delay_steps);

}  // namespace dofc::sim
