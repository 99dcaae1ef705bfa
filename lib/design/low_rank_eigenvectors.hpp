#pragma once

#include <Eigen/Dense>
#include <vector>

namespace dofc::design {

/// Largest block of A0 LowRankEigenvectors takes.
inline constexpr int kLowRankMaxBlock = 4;
/// Residual bound relative to |A|_F |x|_2 (dense solvers reach ~1e-15).
inline constexpr double kLowRankResidual = 1e-11;
/// Wanted eigenvalues closer than this times |A|_F count as repeated.
inline constexpr double kLowRankSeparation = 1e-8;

/// Whether two of values(among[k]) are within `separation` of each other (|x - y| <=
/// separation). O(k log k) for values spread along the real axis.
bool AnyTwoWithin(const Eigen::VectorXcd& values, const std::vector<Eigen::Index>& among,
                  double separation);

/// Right eigenvectors of A = A0 + U V^T (m x m) for eigenvalues already computed, without a
/// dense eigenvector solve: A0 is block diagonal with small blocks (an open loop: one 2 x 2
/// block per mode) and U V^T has a small rank n (the feedback through n pairs). For each
/// eigenvalue lambda, two steps of inverse iteration with A - sigma I, sigma = lambda + a
/// rounding-level offset, each applied by the Woodbury identity
///   (P + U V^T)^-1 = P^-1 - P^-1 U (I + V^T P^-1 U)^-1 V^T P^-1,  P = A0 - sigma I
/// (block-diagonal solves and one n x n LU): O(m n^2) per eigenvalue instead of the dense
/// solver's O(m^3) for all of them.
///
/// Every vector is verified: |A x - lambda x|_2 <= kLowRankResidual |A|_F |x|_2. The method gives
/// up (returns false, `vectors` unspecified) when any vector misses that (lambda at an
/// eigenvalue of A0, where P is singular), or when two wanted eigenvalues are closer than
/// kLowRankSeparation |A|_F (a repeated eigenvalue, where one start vector cannot give independent
/// vectors): the caller then runs a dense solver.
///
/// @param a0      m x m, zero outside `blocks`.
/// @param blocks  index sets partitioning 0..m-1, each of at most kLowRankMaxBlock indices.
/// @param u       m x n.
/// @param vt      n x m (V^T).
/// @param values  the eigenvalues of A (size m).
/// @param wanted  indices into `values` whose vectors are needed.
/// @param a_norm  |A|_F.
/// @param vectors m x wanted.size() on success: column k is the unit eigenvector of
///                values(wanted[k]).
bool LowRankEigenvectors(const Eigen::MatrixXd& a0, const std::vector<std::vector<int>>& blocks,
                         const Eigen::MatrixXd& u, const Eigen::MatrixXd& vt,
                         const Eigen::VectorXcd& values, const std::vector<Eigen::Index>& wanted,
                         double a_norm, Eigen::MatrixXcd& vectors);

}  // namespace dofc::design
