#pragma once

#include <Eigen/Core>
#include <complex>
#include <optional>
#include <string>
#include <vector>

#include "sim/pole_identification.hpp"

namespace dofc::sim {

/// A recorded run of the DOFC loop: the plant's modal state [q (r); q' (r)] at steps 0..K and
/// the forces applied over steps 0..K-1, one column a step.
struct LoopRecord {
  Eigen::MatrixXd states;  ///< 2r x (K + 1).
  Eigen::MatrixXd forces;  ///< n x K [N].
  double period_s = 0.0;   ///< Loop period [s].
};

/// The sensors and the law structure the identified loop is closed with.
struct LoopStructure {
  Eigen::MatrixXd c_rate;  ///< n x 2r: z1 = c_rate x (rate at the stations, no sensor lag).
  Eigen::MatrixXd c_disp;  ///< n x 2r: z2 = c_disp x.
  Eigen::MatrixXi delays;  ///< n x n per-term delays [periods] (sim::DelayedDofcLaw).
  int max_age_steps = 1 << 30;  ///< Terms older than this are left out.
  /// Discrete poles to follow (e.g. the predicted ones of the controlled modes): the identified
  /// loop's root of det M(z) nearest each is found by Newton's method (RefineLoopPole) instead
  /// of a full eigendecomposition. Empty: all poles by the eigendecomposition.
  std::vector<std::complex<double>> seeds;
};

/// What the data say about the loop that ran.
struct LoopIdentification {
  bool ok = false;
  std::string note;           ///< Why nothing could be identified (when !ok).
  std::vector<Pole> poles;    ///< Continuous poles of the identified loop, ascending frequency.
  /// With seeds: per seed, the identified loop's pole that continues it (nullopt if Newton did
  /// not converge near it; then `poles` has every pole).
  std::vector<std::optional<Pole>> followed;
  std::vector<bool> excited;  ///< Per mode (r): whether the data excite it at all.
  Eigen::MatrixXd c1, c2;     ///< Identified gains (n x n; zero where no term is used).
  double plant_residual = 0.0;  ///< ||X1 - A X0 - B U|| / ||X1|| of the plant fit.
  double law_residual = 0.0;    ///< ||U - U_law|| / ||U|| of the law fit.
  Eigen::Index samples = 0;     ///< Steps used (before the response decays to rounding).
  Eigen::Index states = 0;      ///< Order of the identified loop matrix.
};

/// Identifies the loop from the record, in time linear in K and independent of the delays:
/// (1) the plant's one-step map x_{k+1} = A x_k + B u_k by least squares (complete orthogonal
/// decomposition: with an undelayed law u is a function of x and only A + B G C is determined,
/// which is what the closed loop needs); (2) the law u_i(k) = -sum_j [C1_ij z1_j(k - D_ij) +
/// C2_ij z2_j(k - D_ij)] by least squares per pair; (3) the poles of the loop the identified
/// plant and law make with the delays (sim::DelayedLoopMatrix: order 2r + 2n max D, as the
/// prediction's). Only the excited modes (peak modal energy above 1e-18 of the peak total) enter;
/// samples after the state has decayed below 1e-9 of its peak are left out.
/// Not ok, with a note, when the record is empty, non-finite, all zero, too short (fewer than
/// 4 samples per regressor) or no command was ever applied.
LoopIdentification IdentifyLoop(const LoopRecord& record, const LoopStructure& structure);

/// A root z of det M(z) = 0, M(z) = z I - ad - bd K(z) [c_rate; c_disp], the characteristic
/// matrix of the delayed DOFC loop (K(z)_ij = -[C1_ij, C2_ij] z^-D_ij, terms older than
/// max_age_steps left out): the eigenvalues of sim::DelayedLoopMatrix other than 0, found from
/// `z0` by Newton's method on det M (step -1 / tr(M^-1 M')) with matrices of the plant's order
/// only. Better conditioned than the eigenvalues of the (2r + 2n d)-order loop matrix, whose
/// delay line makes them sensitive. nullopt if it does not converge within 60 steps or leaves
/// 0.1 |z0| of the start (the delay line packs roots closely: seed near the root wanted).
std::optional<std::complex<double>> RefineLoopPole(
    const Eigen::MatrixXd& ad, const Eigen::MatrixXd& bd, const Eigen::MatrixXd& c_rate,
    const Eigen::MatrixXd& c_disp, const Eigen::MatrixXd& c1, const Eigen::MatrixXd& c2,
    const Eigen::MatrixXi& delays, int max_age_steps, std::complex<double> z0);

}  // namespace dofc::sim
