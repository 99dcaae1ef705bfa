#pragma once

#include <Eigen/Core>

#include "design/communication_graph.hpp"

namespace dofc::design {

/// Options of SynthesizeSparseGain. Defaults suit gains of up to ~100 pairs.
struct SparseGainOptions {
  int max_iterations = 50000;  ///< ADMM iterations at most. Default 50000.
  /// Stop when the primal residual ||C - Z||_F and the dual residual rho ||Z - Z_prev||_F are
  /// both below tolerance x (1 + the size of the iterates). Default 1e-10.
  double tolerance = 1e-10;
};

/// The best provably stable gain for a communication graph.
struct SparseGain {
  Eigen::MatrixXd c;  ///< n x n, symmetric, positive semidefinite, exact zeros off the graph.
  /// ||W (Theta_I^T C Theta_I - diag(target)) W||_F with W = diag(target)^-1/2: the relative
  /// mismatch of the targeted modal block (0 for the full law).
  double objective = 0.0;
  /// The same for the full law's gain projected onto the graph's pattern and then onto the
  /// positive semidefinite cone (a simple baseline, not itself on the pattern).
  double objective_projected = 0.0;
  int iterations = 0;
  bool converged = false;
};

/// Solves min ||W (Theta_I^T C Theta_I - diag(target)) W||_F over symmetric C >= 0 with
/// C_ij = 0 outside `graph` (a convex semidefinite program), by ADMM (Boyd et al. 2011) on
/// the splitting C = Z: an exact least-squares step over the pattern's free entries (one
/// Cholesky factor, reused), a projection of Z onto the PSD cone (an eigendecomposition of
/// n x n), a dual update; stopped on primal and dual residuals. Any such C keeps Theorem 2.1
/// (S^T C S is PSD), so the structure stays asymptotically stable for any number of modes; only
/// how closely the targeted damping is met is traded. The last iterate is made exactly PSD by
/// adding |lambda_min| I if it is slightly indefinite (the diagonal is always in the pattern).
/// For a full graph the closed form Theta_I^-T diag(target) Theta_I^-1 is returned.
/// Preconditions: theta_i n x n invertible; target n entries > 0; graph.pairs == n.
SparseGain SynthesizeSparseGain(const Eigen::MatrixXd& theta_i, const Eigen::VectorXd& target,
                                const CommunicationGraph& graph,
                                const SparseGainOptions& options = {});

}  // namespace dofc::design
