#include "modal/modal_analysis.hpp"

#include <fmt/format.h>

#include <Eigen/CholmodSupport>
#include <Eigen/Eigenvalues>
#include <Spectra/MatOp/SparseSymMatProd.h>
#include <Spectra/SymGEigsShiftSolver.h>
#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <stdexcept>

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

ModalBasis Dense(const model::Structure& s, const ModalOptions& options) {
  const Eigen::MatrixXd k(s.stiffness);
  const Eigen::MatrixXd m(s.mass);
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> ges(
      k, m, Eigen::ComputeEigenvectors | Eigen::Ax_lBx);
  if (ges.info() != Eigen::Success) {
    // The validated matrices are symmetric, M > 0 and K >= 0, so a failure is the model's
    // scaling (M nearly singular against K): bad input, not an internal error.
    throw InputError(fmt::format(
        "Modal analysis of '{}': the dense generalized eigensolver failed on M, K; check the "
        "units and scaling of the masses and stiffnesses",
        s.source.empty() ? s.name : s.source));
  }
  ModalBasis out;
  out.complete = true;
  out.method = fmt::format("dense generalized symmetric eigensolver (Eigen), all {} modes", s.dof());
  Finish(s, ges.eigenvalues(), ges.eigenvectors(), options, out);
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
  if (!op.TryFactor(sigma) || op.RayleighAfterInverseIteration(s.mass, s.stiffness) <
                                   options.singular_tolerance * scale) {
    sigma = -options.singular_shift * scale;
    if (!op.TryFactor(sigma)) {
      throw InputError(fmt::format(
          "Modal analysis of '{}': K is not positive semidefinite: the Cholesky factorisation of "
          "K - ({:.3g}) M failed; check signs and units of the stiffness export",
          s.source.empty() ? s.name : s.source, sigma));
    }
  }
  Spectra::SparseSymMatProd<double, Eigen::Lower, Eigen::ColMajor, int> bop(s.mass);
  const Eigen::Index ncv = std::min(n, std::max<Eigen::Index>(2 * count + 1, count + 20));
  Spectra::SymGEigsShiftSolver<ShiftInvertOperator,
                               Spectra::SparseSymMatProd<double, Eigen::Lower, Eigen::ColMajor, int>,
                               Spectra::GEigsMode::ShiftInvert>
      eigs(op, bop, count, ncv, sigma);
  eigs.init();
  eigs.compute(Spectra::SortRule::LargestMagn, options.max_restarts, options.tolerance,
               Spectra::SortRule::SmallestAlge);
  if (eigs.info() != Spectra::CompInfo::Successful) {
    throw std::runtime_error(fmt::format(
        "Modal analysis of '{}': shift-invert Lanczos did not converge for {} modes in {} restarts",
        s.name, count, options.max_restarts));
  }
  Eigen::VectorXd lambda = eigs.eigenvalues();
  Eigen::MatrixXd phi = eigs.eigenvectors();
  // Re-normalise against M (Spectra's vectors are B-normalised up to rounding).
  for (Eigen::Index j = 0; j < phi.cols(); ++j) {
    const double norm2 = phi.col(j).dot(s.mass * phi.col(j));
    phi.col(j) /= std::sqrt(norm2);
  }
  ModalBasis out;
  out.complete = false;
  out.shift = sigma;
  out.restarts = eigs.num_iterations();
  out.method = fmt::format(
      "shift-invert Lanczos (Spectra) on a CHOLMOD Cholesky factor of K - sigma M, sigma = {:g}, "
      "lowest {} of {} modes",
      sigma, count, n);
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
