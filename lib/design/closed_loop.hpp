#pragma once

#include <complex>
#include <string>
#include <vector>

#include "design/gain_synthesis.hpp"
#include "model/structure.hpp"

namespace dofc::design {

/// Second-order actuator u'' + beta1 u' + beta2 u = beta2 u_command (thesis Thm 2.4): unit DC
/// gain, natural frequency sqrt(beta2) [rad/s], damping ratio beta1 / (2 sqrt(beta2)).
struct ActuatorDynamics {
  double beta1_per_s = 0.0;   ///< [1/s]; 0 together with beta2 = 0 means an ideal actuator.
  double beta2_per_s2 = 0.0;  ///< [1/s^2].
  /// Drive the actuator with the compensation of eq. 2.28, so the loop keeps the ideal poles and
  /// adds only the actuator's own. Default false (command = -C1 z1 - C2 z2).
  bool compensated = false;
  bool enabled() const { return beta2_per_s2 > 0.0; }
};

/// What the closed loop includes besides the ideal DOFC law.
struct ClosedLoopOptions {
  /// Lumped mass m of every S/A pair [kg], added at its station (Thm 2.5, Ex. 2.2). Default 0.
  double pair_mass_kg = 0.0;
  /// First-order rate-sensor lag z1' + beta z1 = beta S y' (eq. 2.19) [1/s]; 0 = none. The
  /// displacement channel follows eq. 2.20, which with z2(0) = S y(0) gives z2 = S y exactly.
  double sensor_lag_beta_per_s = 0.0;
  ActuatorDynamics actuator;
  /// Analyse the closed loop on all modes when the basis is complete and N <= this. Default 400.
  Eigen::Index full_limit = 400;
  /// Solve the whole state matrix with Eigen's EigenSolver, as before issue 19 (tests compare
  /// the two). Default false: the state matrix is split into the diagonal blocks of its
  /// uncoupled parts (the open loop's modes are 2 x 2 blocks), each solved by LAPACK dgeev.
  bool reference_solver = false;
};

/// One eigenvalue (or conjugate pair, listed once with Im >= 0) of the closed loop.
struct ClosedLoopPole {
  std::complex<double> lambda;
  double damping_ratio = 0.0;    ///< -Re / |lambda| (1 for a stable real pole).
  double frequency_rad_s = 0.0;  ///< |lambda|, the natural frequency.
  bool real = false;
  /// The structural mode (1-based) whose coordinates carry most of this pole's eigenvector
  /// energy (omega_i^2 + |lambda|^2) |v_i|^2, assigned one pole per mode; 0 for the poles left
  /// over (sensor-lag and actuator states, the second real pole of an overdamped or rigid mode).
  int mode = 0;
};

struct ClosedLoop {
  std::vector<ClosedLoopPole> poles;  ///< Every eigenvalue (pairs once), ascending by frequency.
  /// One pole per structural mode 1..modes_used, in mode order (what tables per mode show, so a
  /// rigid mode's double pole at 0 is one row, not two).
  std::vector<ClosedLoopPole> modes;
  double max_real_part = 0.0;         ///< Largest Re(lambda); < 0 means asymptotically stable.
  Eigen::Index modes_used = 0;        ///< r structural modes in the model.
  Eigen::Index states = 0;            ///< State dimension.
  bool reduced = false;               ///< True when modes_used < N.
  std::string model;                  ///< Human-readable description of what was analysed.
  /// Blocks of the state matrix whose eigenvectors came from LowRankEigenvectors (inverse
  /// iteration on given eigenvalues) instead of dgeev's own: how the analysis ran.
  int low_rank_blocks = 0;
  /// Of those, the blocks whose eigenvalues came from LowRankEigenvalues instead of dgeev.
  int low_rank_value_blocks = 0;
};

/// Closed-loop eigenvalues of M q'' + D q' + K q = Theta^T u in the modal coordinates of
/// `basis` (the first `modes` modes; all when the basis is complete and N <= full_limit),
/// u = -C1 z1 - C2 z2, with pair masses, sensor lag and actuator dynamics as configured.
/// Preconditions: basis from the same structure; stations valid; gains n x n.
ClosedLoop AnalyseClosedLoop(const model::Structure& structure, const modal::ModalBasis& basis,
                             const std::vector<int>& stations, const Gains& gains,
                             const ClosedLoopOptions& options);

/// Phi_r^T D Phi_r for the structure's damping model (r x r, r = basis.count()).
Eigen::MatrixXd ModalDamping(const model::Structure& structure, const modal::ModalBasis& basis);

}  // namespace dofc::design
