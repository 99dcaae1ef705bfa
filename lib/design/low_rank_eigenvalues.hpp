#pragma once

#include <Eigen/Dense>
#include <vector>

namespace dofc::design {

/// Most Newton steps LowRankEigenvalues takes per value before it gives up.
inline constexpr int kLowRankMaxSteps = 8;

/// What one LowRankEigenvalues call did.
struct LowRankEigenvalueStats {
  /// Sweeps run (each steps every value not yet converged once).
  int sweeps = 0;
  /// Newton steps, summed over the values.
  long steps = 0;
};

/// Whether the feedback's rank n is small enough against the state count m for the
/// single-precision solve plus LowRankEigenvalues to beat dgeev: n^2 <= m / 4 (a sweep costs about
/// 4 n^2 m^2 flops, dgeev about 7 m^3).
bool LowRankEigenvaluesPay(Eigen::Index m, Eigen::Index n);

/// Refines approximate eigenvalues of A = A0 + U V^T (m x m, real) to double precision without
/// a dense solve: A0 is block diagonal with blocks of one or two states (an open loop: one 2 x 2
/// block per mode) and U V^T has a small rank n (the feedback through n pairs). The eigenvalues
/// are the zeros of
///   det(A - z I) = prod_k det(A0_k - z I) * det(S(z)),  S(z) = I_n + V^T (A0 - z I)^-1 U,
/// and each value takes Newton steps z <- z - 1 / (g'/g)(z) on that determinant g, with
/// g'/g = sum_k d/dz log det(A0_k - zI) + trace(S^-1 S'). S and S' of every value come from one
/// matrix product per sweep: O(n^2 m) per value instead of dgeev's O(m^3) for all of them.
///
/// `values` are the start values on entry (size m, closed under conjugation, each pair with
/// Im > 0 first and a real value with Im exactly 0: a single-precision dgeev's output, see
/// modal::NonsymmetricEigenvaluesSingle) and the refined ones on success, in the same order. A
/// pair stays a pair (stepped as one value) and a real value real.
///
/// Gives up (returns false, `values` unspecified) when a block has more than two states or the
/// sizes disagree; when a value has not converged within kLowRankMaxSteps steps (converged: a
/// step below 4 eps times its magnitude; or below 1e-12 times it and no longer shrinking by 4
/// each step; or below 1e-9 times it with the next step, predicted from the quadratic
/// convergence of the last two, below eps times it); when a value moved farther than 1e-5 |A|_F
/// from its start (it went to another eigenvalue); when a value is not finite; when two values are
/// closer than kLowRankSeparation |A|_F (two starts that reached one eigenvalue, or a repeated
/// one); or when the sum of the values, or of their squares, is not trace(A), or trace(A^2), to
/// 1e-9 of the sum of their magnitudes (of their squared magnitudes). The caller then runs a dense
/// solver. Each value is not verified here: LowRankEigenvectors checks every listed value's
/// residual.
///
/// @param a0      m x m, zero outside `blocks`.
/// @param blocks  index sets partitioning 0..m-1, each of one or two indices.
/// @param u       m x n.
/// @param vt      n x m (V^T).
/// @param a_norm  |A|_F.
/// @param values  m start values in, m eigenvalues out.
/// @param stats   if not null: what the iteration did.
bool LowRankEigenvalues(const Eigen::MatrixXd& a0, const std::vector<std::vector<int>>& blocks,
                        const Eigen::MatrixXd& u, const Eigen::MatrixXd& vt, double a_norm,
                        Eigen::VectorXcd& values, LowRankEigenvalueStats* stats = nullptr);

/// Right eigenvectors of A = A0 + U V^T (A0 of blocks of one or two states, as for
/// LowRankEigenvalues) for given eigenvalues: LowRankEigenvectors' method (two steps of inverse
/// iteration with A - sigma I, sigma = lambda + a rounding-level offset, by the Woodbury
/// identity, from the same start vector), with S(sigma) = I + V^T (A0 - sigma I)^-1 U of every
/// eigenvalue from one matrix product: O(m n) per vector after it, instead of O(m n^2). Every
/// vector is verified as LowRankEigenvectors verifies its own: |A x - lambda x|_2 <=
/// kLowRankResidual |A|_F, |x|_2 = 1; those that miss are returned for the caller to compute
/// otherwise.
///
/// @param values   the eigenvalues of A.
/// @param wanted   indices into `values` whose vectors are needed.
/// @param vectors  m x wanted.size(): column k the unit eigenvector of values(wanted[k]), except
///                 for the returned k (unspecified there).
/// @return the positions k in `wanted` whose vector missed the residual bound (all of them when
///         a block has more than two states).
std::vector<size_t> BatchedLowRankEigenvectors(const Eigen::MatrixXd& a0,
                                               const std::vector<std::vector<int>>& blocks,
                                               const Eigen::MatrixXd& u, const Eigen::MatrixXd& vt,
                                               const Eigen::VectorXcd& values,
                                               const std::vector<Eigen::Index>& wanted,
                                               double a_norm, Eigen::MatrixXcd& vectors);

}  // namespace dofc::design
