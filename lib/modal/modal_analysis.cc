#include "modal/modal_analysis.hpp"

#include <Spectra/MatOp/SparseSymMatProd.h>
#include <Spectra/SymEigsShiftSolver.h>
#include <Spectra/SymGEigsShiftSolver.h>
#include <fmt/format.h>

#include <Eigen/CholmodSupport>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <stdexcept>

#include "modal/dense_lapack.hpp"
#include "model/input_error.hpp"

namespace dofc::modal {
namespace {

using model::InputError;
using model::SparseMatrix;

// y = (K - sigma M)^{-1} x through a CHOLMOD Cholesky factorisation, the operator Spectra's
// shift-invert mode needs.
class ShiftInvertOperator {
 public:
  using Scalar = double;

  ShiftInvertOperator(const SparseMatrix& k, const SparseMatrix& m) : k_(k), m_(m) {}

  Eigen::Index rows() const { return k_.rows(); }
  Eigen::Index cols() const { return k_.cols(); }

  // Factorises K - sigma M; returns false when it is not positive definite.
  bool TryFactor(double sigma) {
    solver_ = std::make_unique<Eigen::CholmodDecomposition<SparseMatrix, Eigen::Lower>>();
    const SparseMatrix shifted = sigma == 0.0 ? k_ : SparseMatrix(k_ - sigma * m_);
    // Supernodal or simplicial as CHOLMOD sees fit, but always an LL^T factor: a simplicial
    // LDL^T would accept an indefinite K (negative pivots) without complaint. The warning CHOLMOD
    // prints on failure is silenced: the caller turns the failure into a message.
    solver_->cholmod().final_asis = 0;
    solver_->cholmod().final_ll = 1;
    solver_->cholmod().print = 0;
    solver_->compute(shifted);
    return solver_->info() == Eigen::Success && solver_->cholmod().status == CHOLMOD_OK;
  }

  // Spectra calls this with the shift given to the solver; the factor already exists.
  void set_shift(const Scalar& /*sigma*/) {}

  // One step of inverse iteration from a seeded random start; returns the Rayleigh quotient
  // x^T K x / x^T M x, an upper bound that is close to the lowest eigenvalue when K is nearly
  // singular.
  double RayleighAfterInverseIteration(const SparseMatrix& m, const SparseMatrix& k) const {
    std::mt19937 rng(12345);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    Eigen::VectorXd v(rows());
    for (Eigen::Index i = 0; i < v.size(); ++i) v(i) = u(rng);
    const Eigen::VectorXd x = solver_->solve(m * v);
    if (!x.allFinite()) return 0.0;
    return x.dot(k * x) / x.dot(m * x);
  }

  void perform_op(const Scalar* x_in, Scalar* y_out) const {
    Eigen::Map<const Eigen::VectorXd> x(x_in, rows());
    Eigen::Map<Eigen::VectorXd> y(y_out, rows());
    y = solver_->solve(x);
  }

 private:
  const SparseMatrix& k_;
  const SparseMatrix& m_;
  std::unique_ptr<Eigen::CholmodDecomposition<SparseMatrix, Eigen::Lower>> solver_;
};

// y = S (K - sigma M)^{-1} S x, S = M^{1/2} for a diagonal M: the shift-invert operator of the
// standard problem (M^-1/2 K M^-1/2) psi = lambda psi, psi = M^{1/2} phi, on the same factor.
class ScaledShiftInvertOperator {
 public:
  using Scalar = double;

  ScaledShiftInvertOperator(const ShiftInvertOperator& op, const Eigen::VectorXd& sqrt_mass)
      : op_(op), s_(sqrt_mass), x_(sqrt_mass.size()), y_(sqrt_mass.size()) {}

  Eigen::Index rows() const { return s_.size(); }
  Eigen::Index cols() const { return s_.size(); }
  void set_shift(const Scalar& /*sigma*/) {}

  void perform_op(const Scalar* x_in, Scalar* y_out) const {
    Eigen::Map<const Eigen::VectorXd> x(x_in, rows());
    Eigen::Map<Eigen::VectorXd> y(y_out, rows());
    x_ = s_.cwiseProduct(x);
    op_.perform_op(x_.data(), y_.data());
    y = s_.cwiseProduct(y_);
  }

 private:
  const ShiftInvertOperator& op_;
  const Eigen::VectorXd& s_;
  mutable Eigen::VectorXd x_, y_;
};

double StiffnessScale(const model::Structure& s) {
  double scale = 0.0;
  for (Eigen::Index i = 0; i < s.dof(); ++i) {
    const double m = s.mass.coeff(i, i);
    if (m > 0.0) scale = std::max(scale, s.stiffness.coeff(i, i) / m);
  }
  return scale > 0.0 ? scale : 1.0;
}

// Turns eigenvalues into frequencies, counts rigid modes and fixes the sign of each shape.
void Finish(const model::Structure& s, const Eigen::VectorXd& lambda, Eigen::MatrixXd phi,
            const ModalOptions& options, ModalBasis& out) {
  const double scale = StiffnessScale(s);
  const double rigid = options.rigid_tolerance * scale;
  if (lambda.size() > 0 && lambda(0) < -1e3 * rigid) {
    throw InputError(fmt::format(
        "Modal analysis of '{}': K is not positive semidefinite: eigenvalue omega^2 = {:.6g} < 0; "
        "check signs and units of the stiffness export",
        s.source.empty() ? s.name : s.source, lambda(0)));
  }
  out.omega_rad_s.resize(lambda.size());
  out.rigid_modes = 0;
  for (Eigen::Index j = 0; j < lambda.size(); ++j) {
    if (lambda(j) < rigid) {
      out.omega_rad_s(j) = 0.0;
      ++out.rigid_modes;
    } else {
      out.omega_rad_s(j) = std::sqrt(lambda(j));
    }
    Eigen::Index at = 0;
    phi.col(j).cwiseAbs().maxCoeff(&at);
    if (phi(at, j) < 0.0) phi.col(j) = -phi.col(j);
  }
  out.phi = std::move(phi);
}

// The diagonal of M when M has no nonzero off-diagonal entry (lumped masses) and every
// diagonal entry is positive; else empty.
Eigen::VectorXd PositiveDiagonalOf(const SparseMatrix& m) {
  for (Eigen::Index j = 0; j < m.outerSize(); ++j) {
    for (SparseMatrix::InnerIterator it(m, j); it; ++it) {
      if (it.row() != j && it.value() != 0.0) return {};
    }
  }
  Eigen::VectorXd d = m.diagonal();
  if (!(d.array() > 0.0).all()) return {};
  return d;
}

bool IsTridiagonal(const SparseMatrix& a) {
  for (Eigen::Index j = 0; j < a.outerSize(); ++j) {
    for (SparseMatrix::InnerIterator it(a, j); it; ++it) {
      if (it.value() != 0.0 && std::abs(it.row() - j) > 1) return false;
    }
  }
  return true;
}

[[noreturn]] void DenseFailed(const model::Structure& s) {
  // The validated matrices are symmetric, M > 0 and K >= 0, so a failure is the model's
  // scaling (M nearly singular against K): bad input, not an internal error.
  throw InputError(fmt::format(
      "Modal analysis of '{}': the dense generalized eigensolver failed on M, K; check the "
      "units and scaling of the masses and stiffnesses",
      s.source.empty() ? s.name : s.source));
}

// Before issue 19 (and the fallback): Eigen's dense generalized solver.
ModalBasis DenseEigen(const model::Structure& s, const ModalOptions& options) {
  const Eigen::MatrixXd k(s.stiffness);
  const Eigen::MatrixXd m(s.mass);
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> ges(
      k, m, Eigen::ComputeEigenvectors | Eigen::Ax_lBx);
  if (ges.info() != Eigen::Success) DenseFailed(s);
  ModalBasis out;
  out.complete = true;
  out.method =
      fmt::format("dense generalized symmetric eigensolver (Eigen), all {} modes", s.dof());
  Finish(s, ges.eigenvalues(), ges.eigenvectors(), options, out);
  return out;
}

// LAPACK. A diagonal M (lumped masses) gives the standard problem of
// M^-1/2 K M^-1/2 psi = omega^2 psi, phi = M^-1/2 psi (M-orthonormal because psi is
// orthonormal); a tridiagonal K (a chain) keeps it tridiagonal, solved by MRRR in O(N^2)
// instead of O(N^3). Any other M: dsygvd, as scipy.linalg.eigh(K, M).
ModalBasis Dense(const model::Structure& s, const ModalOptions& options) {
  if (options.reference_solvers) return DenseEigen(s, options);
  const Eigen::Index n = s.dof();
  const Eigen::VectorXd md = PositiveDiagonalOf(s.mass);
  Eigen::VectorXd lambda;
  Eigen::MatrixXd phi;
  std::string how;
  bool ok = false;
  if (md.size() == n) {
    const Eigen::VectorXd inv_sqrt = md.cwiseSqrt().cwiseInverse();
    if (IsTridiagonal(s.stiffness)) {
      Eigen::VectorXd d(n), e(std::max<Eigen::Index>(n - 1, 0));
      for (Eigen::Index i = 0; i < n; ++i) d(i) = s.stiffness.coeff(i, i) / md(i);
      for (Eigen::Index i = 0; i + 1 < n; ++i) {
        e(i) = s.stiffness.coeff(i + 1, i) * inv_sqrt(i) * inv_sqrt(i + 1);
      }
      Eigen::MatrixXd psi;
      ok = TridiagonalEigen(d, e, lambda, psi);
      if (ok) phi = inv_sqrt.asDiagonal() * psi;
      how = "tridiagonal M^-1/2 K M^-1/2 (diagonal M), LAPACK dstemr";
    } else {
      Eigen::MatrixXd ks =
          inv_sqrt.asDiagonal() * Eigen::MatrixXd(s.stiffness) * inv_sqrt.asDiagonal();
      ok = SymmetricEigen(ks, lambda);
      if (ok) phi = inv_sqrt.asDiagonal() * ks;
      how = "M^-1/2 K M^-1/2 (diagonal M), LAPACK dsyevd";
    }
  } else {
    Eigen::MatrixXd k(s.stiffness);
    Eigen::MatrixXd m(s.mass);
    ok = GeneralizedSymmetricEigen(k, m, lambda);
    if (ok) phi = std::move(k);
    how = "generalized, LAPACK dsygvd";
  }
  if (!ok || !lambda.allFinite() || !phi.allFinite()) return DenseEigen(s, options);
  ModalBasis out;
  out.complete = true;
  out.method = fmt::format("dense symmetric eigensolver ({}), all {} modes", how, n);
  Finish(s, lambda, std::move(phi), options, out);
  return out;
}

ModalBasis Sparse(const model::Structure& s, Eigen::Index count, const ModalOptions& options) {
  const Eigen::Index n = s.dof();
  if (count >= n) {
    throw InputError(fmt::format(
        "Modal analysis of '{}': {} modes requested from the sparse solver but N = {}; ask for "
        "fewer modes (pairs + residual modes < N)",
        s.name, count, n));
  }
  ShiftInvertOperator op(s.stiffness, s.mass);
  const double scale = StiffnessScale(s);
  double sigma = 0.0;
  // K itself when it is safely positive definite; otherwise (rigid-body modes make it singular,
  // and a rounding-level positive pivot can hide that) a small negative shift.
  if (!op.TryFactor(sigma) ||
      op.RayleighAfterInverseIteration(s.mass, s.stiffness) < options.singular_tolerance * scale) {
    sigma = -options.singular_shift * scale;
    if (!op.TryFactor(sigma)) {
      throw InputError(fmt::format(
          "Modal analysis of '{}': K is not positive semidefinite: the Cholesky factorisation of "
          "K - ({:.3g}) M failed; check signs and units of the stiffness export",
          s.source.empty() ? s.name : s.source, sigma));
    }
  }
  const Eigen::Index ncv = std::min(n, std::max<Eigen::Index>(2 * count + 1, count + 20));
  const auto fail = [&] {
    throw std::runtime_error(fmt::format(
        "Modal analysis of '{}': shift-invert Lanczos did not converge for {} modes in {} restarts",
        s.name, count, options.max_restarts));
  };
  Eigen::VectorXd lambda;
  Eigen::MatrixXd phi;
  Eigen::Index restarts = 0;
  const Eigen::VectorXd mass_diagonal =
      options.reference_solvers ? Eigen::VectorXd() : PositiveDiagonalOf(s.mass);
  const bool standard = mass_diagonal.size() == n;
  if (standard) {
    // Lumped masses: the standard problem of M^-1/2 K M^-1/2, whose Lanczos needs no M products
    // (plain dot products instead of M inner products), on the same factor of K - sigma M.
    const Eigen::VectorXd sqrt_mass = mass_diagonal.cwiseSqrt();
    ScaledShiftInvertOperator scaled(op, sqrt_mass);
    Spectra::SymEigsShiftSolver<ScaledShiftInvertOperator> eigs(scaled, count, ncv, sigma);
    eigs.init();
    eigs.compute(Spectra::SortRule::LargestMagn, options.max_restarts, options.tolerance,
                 Spectra::SortRule::SmallestAlge);
    if (eigs.info() != Spectra::CompInfo::Successful) fail();
    lambda = eigs.eigenvalues();
    phi = sqrt_mass.cwiseInverse().asDiagonal() * eigs.eigenvectors();
    restarts = eigs.num_iterations();
  } else {
    Spectra::SparseSymMatProd<double, Eigen::Lower, Eigen::ColMajor, int> bop(s.mass);
    Spectra::SymGEigsShiftSolver<
        ShiftInvertOperator, Spectra::SparseSymMatProd<double, Eigen::Lower, Eigen::ColMajor, int>,
        Spectra::GEigsMode::ShiftInvert>
        eigs(op, bop, count, ncv, sigma);
    eigs.init();
    eigs.compute(Spectra::SortRule::LargestMagn, options.max_restarts, options.tolerance,
                 Spectra::SortRule::SmallestAlge);
    if (eigs.info() != Spectra::CompInfo::Successful) fail();
    lambda = eigs.eigenvalues();
    phi = eigs.eigenvectors();
    restarts = eigs.num_iterations();
  }
  // Re-normalise against M (Spectra's vectors are B-normalised up to rounding).
  for (Eigen::Index j = 0; j < phi.cols(); ++j) {
    const double norm2 = phi.col(j).dot(s.mass * phi.col(j));
    phi.col(j) /= std::sqrt(norm2);
  }
  ModalBasis out;
  out.complete = false;
  out.shift = sigma;
  out.restarts = restarts;
  out.method = fmt::format(
      "shift-invert Lanczos (Spectra{}) on a CHOLMOD Cholesky factor of K - sigma M, sigma = {:g}, "
      "lowest {} of {} modes",
      standard ? ", standard form M^-1/2 K M^-1/2 (diagonal M)" : "", sigma, count, n);
  Finish(s, lambda, std::move(phi), options, out);
  return out;
}

}  // namespace

ModalBasis ComputeModes(const model::Structure& structure, Eigen::Index count,
                        const ModalOptions& options) {
  if (count < 1) throw std::invalid_argument("ComputeModes: count must be >= 1");
  if (!options.force_sparse && structure.dof() <= options.dense_limit) {
    return Dense(structure, options);
  }
  return Sparse(structure, count, options);
}

}  // namespace dofc::modal
