#pragma once

#include <string>

#include "model/structure.hpp"

namespace dofc::model {

/// What ValidateStructure checks beyond shapes, finiteness and symmetry.
struct ValidationOptions {
  /// Largest N for which definiteness of M, K and D is decided here by dense factorisation
  /// (exact eigenvalues up to kExactEigenLimit). Above it M is checked by a sparse Cholesky
  /// and K by the modal solver's shifted factorisation (ModalAnalysis throws InputError).
  /// Default 2000.
  Eigen::Index dense_limit = 2000;
  /// Relative tolerance for symmetry: |A_ij - A_ji| <= tol * max|A|. Default 1e-10.
  double symmetry_tolerance = 1e-10;
  /// Relative tolerance for semidefiniteness: lambda_min >= -tol * max|diag(A)|. Default 1e-9.
  double definiteness_tolerance = 1e-9;
};

/// Range of the magnitude of a nonzero matrix entry: squares and products of entries must stay
/// finite and normal in the modal analysis (SI models are many orders of magnitude inside it).
inline constexpr double kMinEntryMagnitude = 1e-100;
inline constexpr double kMaxEntryMagnitude = 1e100;

/// Below this N the definiteness messages quote the exact extreme eigenvalue.
inline constexpr Eigen::Index kExactEigenLimit = 500;

/// Checks a structure before anything is computed from it.
/// @throws InputError naming the matrix, the entry (1-based row, column) or eigenvalue, the
///   source and what to do: M, K, D not square or of different sizes; a NaN or Inf or a nonzero
///   entry outside [kMinEntryMagnitude, kMaxEntryMagnitude]; a
///   non-symmetric matrix (the worst pair); M not positive definite; K or D not positive
///   semidefinite (N <= dense_limit, and M in sparse form always).
void ValidateStructure(const Structure& structure, const ValidationOptions& options = {});

}  // namespace dofc::model
