#pragma once

#include <vector>

#include "modal/modal_analysis.hpp"
#include "model/structure.hpp"

namespace dofc::sim {

/// Physical extras of the plant beyond M, D, K (thesis Theorems 2.3-2.5).
struct PlantOptions {
  double pair_mass_kg = 0.0;           ///< Lumped S/A mass at each station [kg] (Thm 2.5).
  double sensor_lag_beta_per_s = 0.0;  ///< Rate-sensor lag z1' = beta (S y' - z1); 0 = none.
  double actuator_beta1_per_s = 0.0;   ///< u'' + beta1 u' + beta2 u = beta2 u_cmd; beta2 = 0:
  double actuator_beta2_per_s2 = 0.0;  ///< ideal actuator (u = u_cmd).
  bool has_lag() const { return sensor_lag_beta_per_s > 0.0; }
  bool has_actuator() const { return actuator_beta2_per_s2 > 0.0; }
};

/// Continuous plant x' = A x + B u_cmd in the modal coordinates of r modes, with n stations:
/// x = [q (r), q' (r), z1 (n, if lag), u (n), u' (n) (if actuator)].
/// Outputs: z1 = C_rate x (rate measurement), z2 = C_disp x = Theta q (displacement),
/// applied force f = F x + F_in u_cmd.
struct PlantStateSpace {
  Eigen::MatrixXd a;       ///< dim x dim.
  Eigen::MatrixXd b;       ///< dim x n.
  Eigen::MatrixXd c_rate;  ///< n x dim.
  Eigen::MatrixXd c_disp;  ///< n x dim.
  Eigen::MatrixXd f;       ///< n x dim: actuator force from the state (zero without actuator).
  Eigen::MatrixXd f_in;    ///< n x n: direct feedthrough of the command (I without actuator).
  Eigen::MatrixXd theta;   ///< n x r: S Phi.
  Eigen::Index modes = 0;
  Eigen::Index pairs = 0;
  Eigen::Index lag_offset = -1;       ///< Index of z1 in x, or -1.
  Eigen::Index actuator_offset = -1;  ///< Index of u in x, or -1.
  Eigen::Index dim() const { return a.rows(); }
};

/// The diagonal of Phi_r^T D Phi_r for the damping models that make it diagonal (modal ratios,
/// Rayleigh, none): r entries [1/s]. Precondition: the model is not explicit (an explicit D
/// gives a full matrix: use ModalDampingMatrix).
Eigen::VectorXd ModalDampingDiagonal(const model::Structure& structure,
                                     const modal::ModalBasis& basis);

/// Phi_r^T D Phi_r for the structure's damping model (r x r).
Eigen::MatrixXd ModalDampingMatrix(const model::Structure& structure,
                                   const modal::ModalBasis& basis);

/// Builds the plant on the first `modes` modes of `basis` (all when modes < 0).
/// Preconditions: stations are valid 1-based DOF indices; options non-negative.
PlantStateSpace BuildPlant(const model::Structure& structure, const modal::ModalBasis& basis,
                           const std::vector<int>& stations, const PlantOptions& options,
                           Eigen::Index modes = -1);

/// Total energy of thesis eq. 2.66, E = sum_i (omega_i^2 x_i^2 + x_i'^2), from the plant state.
double ModalEnergy(const Eigen::VectorXd& omega_rad_s, const Eigen::VectorXd& state);

}  // namespace dofc::sim
