#pragma once

#include <string>

#include "model/structure.hpp"

namespace dofc::modal {

/// How ComputeModes solves K phi = omega^2 M phi.
struct ModalOptions {
  /// Structures with N <= dense_limit are solved densely for all N modes. Default 2000.
  Eigen::Index dense_limit = 2000;
  /// Use the sparse solver even below dense_limit (for tests and benchmarks). Default false.
  bool force_sparse = false;
  /// Relative convergence tolerance of the Lanczos iteration. Default 1e-13.
  double tolerance = 1e-13;
  /// Maximum number of Lanczos restarts. Default 1000.
  Eigen::Index max_restarts = 1000;
  /// omega^2 below rigid_tolerance * max(K_ii / M_ii) is a rigid-body mode (omega = 0).
  /// Default 1e-13 (a 1e6-mass uniform chain's first mode is at 5e-12).
  double rigid_tolerance = 1e-13;
  /// K counts as singular when one inverse-iteration Rayleigh quotient falls below
  /// singular_tolerance * max(K_ii / M_ii); the sparse solver then factorises
  /// K + singular_shift * max(K_ii / M_ii) M instead. Defaults 1e-12 and 1e-10.
  double singular_tolerance = 1e-12;
  double singular_shift = 1e-10;
  /// Use the solvers of before issue 19 (tests compare them with the faster ones): Eigen's
  /// dense generalized eigensolver, and Spectra's generalized shift-invert Lanczos with the M
  /// inner product for every M. Default false: dense structures are solved by LAPACK (a
  /// diagonal M turns K phi = omega^2 M phi into a standard problem of M^-1/2 K M^-1/2, solved
  /// by MRRR when that is tridiagonal, else by dsyevd; any other M by dsygvd), and a diagonal M
  /// is scaled the same way for the sparse solver (standard Lanczos, no M products).
  bool reference_solvers = false;
};

/// Mass-normalised modes, ascending: Phi^T M Phi = I, Phi^T K Phi = diag(omega^2).
struct ModalBasis {
  Eigen::VectorXd omega_rad_s;   ///< r natural frequencies [rad/s], ascending; rigid modes 0.
  Eigen::MatrixXd phi;           ///< N x r mode shapes; the largest |entry| of each is positive.
  bool complete = false;         ///< True iff r == N (every mode computed).
  Eigen::Index rigid_modes = 0;  ///< How many of the r modes are rigid-body modes.
  std::string method;            ///< Human-readable description of the solver that ran.
  double shift = 0.0;            ///< Shift sigma of the sparse factorisation K - sigma M.
  Eigen::Index restarts = 0;     ///< Lanczos restarts used (sparse only).
  Eigen::Index dof() const { return phi.rows(); }
  Eigen::Index count() const { return phi.cols(); }
};

/// Computes the lowest `count` modes of the structure (all modes when N <= dense_limit and not
/// force_sparse; `count` is then ignored). Sparse: shift-invert Lanczos (Spectra) on a CHOLMOD
/// Cholesky factorisation of K - sigma M, sigma = 0 when K is positive definite, else a small
/// negative shift so rigid-body modes are found.
/// Preconditions: the structure passed model::ValidateStructure; 1 <= count.
/// @throws model::InputError if K is found indefinite (negative eigenvalue or failed shifted
///   factorisation) and std::runtime_error if the iteration does not converge.
ModalBasis ComputeModes(const model::Structure& structure, Eigen::Index count,
                        const ModalOptions& options = {});

}  // namespace dofc::modal
