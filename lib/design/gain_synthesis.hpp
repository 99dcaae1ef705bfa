#pragma once

#include <cmath>
#include <vector>

#include "modal/modal_analysis.hpp"

namespace dofc::design {

/// Theta = S Phi restricted to `stations` (1-based DOF indices): n x r.
Eigen::MatrixXd StationRows(const modal::ModalBasis& basis, const std::vector<int>& stations);

/// Conditioning of Theta_I = S Phi_I (n x n, the stations' rows of the first n modes).
struct ThetaConditioning {
  double sigma_min = 0.0;  ///< Smallest singular value of Theta_I.
  double sigma_max = 0.0;  ///< Largest singular value of Theta_I.
  double condition() const { return sigma_min > 0.0 ? sigma_max / sigma_min : INFINITY; }
};
ThetaConditioning ConditionOf(const Eigen::MatrixXd& theta_i);

/// DOFC gains of thesis section 2.3 (eq. 2.53): C = Theta_I^{-T} Lambda* Theta_I^{-1}.
struct Gains {
  Eigen::MatrixXd rate;          ///< C1, n x n, symmetric [N s/m].
  Eigen::MatrixXd displacement;  ///< C2, n x n, symmetric [N/m]; zero when not prescribed.
  Eigen::VectorXd rate_diag;     ///< Lambda* = diag of the prescribed block of Phi^T B1 Phi.
  Eigen::VectorXd displacement_diag;  ///< Omega-bar diagonal (empty when not prescribed).
  ThetaConditioning theta;
};

/// Computes C1 (and C2 when `displacement_diag` is not empty) for the given stations.
/// `rate_diag` and `displacement_diag` have n entries, all > 0.
/// Preconditions: stations valid and distinct, basis.count() >= n.
/// @throws model::InputError when Theta_I is singular or its condition number exceeds
///   `max_condition`, naming the stations and the mode they cannot see (or cannot tell apart).
Gains SynthesizeGains(const modal::ModalBasis& basis, const std::vector<int>& stations,
                      const Eigen::VectorXd& rate_diag, const Eigen::VectorXd& displacement_diag,
                      double max_condition);

}  // namespace dofc::design
