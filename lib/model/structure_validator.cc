#include "model/structure_validator.hpp"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/SparseCholesky>
#include <cmath>

#include "model/input_error.hpp"

namespace dofc::model {
namespace {

struct Named {
  const char* name;  // "M", "K", "D"
  const SparseMatrix& matrix;
};

void CheckFinite(const Named& a, const std::string& source) {
  for (int k = 0; k < a.matrix.outerSize(); ++k) {
    for (SparseMatrix::InnerIterator it(a.matrix, k); it; ++it) {
      if (!std::isfinite(it.value())) {
        throw InputError(
            fmt::format("Structure '{}': {}({},{}) = {} is not finite; fix the model or its export",
                        source, a.name, it.row() + 1, it.col() + 1, it.value()));
      }
      const double magnitude = std::abs(it.value());
      if (magnitude > kMaxEntryMagnitude || (magnitude > 0.0 && magnitude < kMinEntryMagnitude)) {
        throw InputError(fmt::format(
            "Structure '{}': {}({},{}) = {} is outside [{:g}, {:g}] in magnitude: products of "
            "such entries overflow or underflow and the modes are lost; check the units of the "
            "model or its export",
            source, a.name, it.row() + 1, it.col() + 1, it.value(), kMinEntryMagnitude,
            kMaxEntryMagnitude));
      }
    }
  }
}

void CheckSymmetric(const Named& a, const std::string& source, double tolerance) {
  const SparseMatrix at = a.matrix.transpose();
  const SparseMatrix diff = a.matrix - at;
  double worst = 0.0;
  Eigen::Index wr = 0;
  Eigen::Index wc = 0;
  for (int k = 0; k < diff.outerSize(); ++k) {
    for (SparseMatrix::InnerIterator it(diff, k); it; ++it) {
      if (std::abs(it.value()) > worst) {
        worst = std::abs(it.value());
        wr = it.row();
        wc = it.col();
      }
    }
  }
  // nonZeros(), not size(): a matrix with no stored entries (all zeros) has an empty coeffs().
  const double scale = a.matrix.nonZeros() > 0 ? a.matrix.coeffs().cwiseAbs().maxCoeff() : 0.0;
  if (worst > tolerance * scale) {
    throw InputError(
        fmt::format("Structure '{}': {} is not symmetric: {}({},{}) = {} but {}({},{}) = {} "
                    "(difference {:.3g}, "
                    "tolerance {:.3g}); export the full symmetric matrix or use a 'symmetric' "
                    "Matrix Market file",
                    source, a.name, a.name, wr + 1, wc + 1, a.matrix.coeff(wr, wc), a.name, wc + 1,
                    wr + 1, a.matrix.coeff(wc, wr), worst, tolerance * scale));
  }
}

double MaxAbsDiagonal(const SparseMatrix& a) {
  return a.diagonal().size() > 0 ? a.diagonal().cwiseAbs().maxCoeff() : 0.0;
}

// True when a sparse LDL^T of A - shift I proves what the dense checks below would decide, so
// they can be skipped: `strict` (want lambda_min > tol): A - 1.5 tol I has every pivot above
// tol / 4, so lambda_min > 1.5 tol - |E| > tol; otherwise (want lambda_min >= -tol): A + tol/2 I
// has every pivot above tol / 4, so lambda_min > -tol/2 - |E| > -tol. |E|, the factorisation's
// backward error, is ~ c^2 eps max|a_ii| for c nonzeros per column of L: far below tol / 2 =
// 5e-10 max|a_ii| by default. Every dense pivot and eigenvalue is >= lambda_min, so the dense
// checks would pass; when this is not decisive (near-singular, indefinite or tiny margins) they
// run and decide, with their messages.
bool SparseProvesDefinite(const SparseMatrix& a, double tol, bool strict) {
  if (!(tol > 0.0)) return false;
  SparseMatrix shifted = a;
  const double shift = strict ? -1.5 * tol : 0.5 * tol;
  for (Eigen::Index i = 0; i < a.rows(); ++i) shifted.coeffRef(i, i) += shift;
  Eigen::SimplicialLDLT<SparseMatrix> ldlt(shifted);
  return ldlt.info() == Eigen::Success && ldlt.vectorD().size() == a.rows() &&
         ldlt.vectorD().allFinite() && ldlt.vectorD().minCoeff() > 0.25 * tol;
}

// Checks definiteness. `strict` true: positive definite; false: positive semidefinite.
void CheckDefinite(const Named& a, const std::string& source, bool strict,
                   const ValidationOptions& options) {
  const Eigen::Index n = a.matrix.rows();
  const double tol = options.definiteness_tolerance * MaxAbsDiagonal(a.matrix);
  const char* want = strict ? "positive definite" : "positive semidefinite";
  // A negative (or, for PD, non-positive) diagonal entry is decisive and easy to locate.
  for (Eigen::Index i = 0; i < n; ++i) {
    const double d = a.matrix.coeff(i, i);
    if (strict ? d <= 0.0 : d < -tol) {
      throw InputError(fmt::format(
          "Structure '{}': {} is not {}: diagonal entry {}({},{}) = {}; {}", source, a.name, want,
          a.name, i + 1, i + 1, d,
          strict ? "every DOF needs a positive mass (a massless DOF must be condensed out)"
                 : "check signs and units of the export"));
    }
  }
  // A diagonal matrix (lumped masses) is decided by its diagonal alone: its eigenvalues and its
  // LDL^T pivots are the diagonal entries, so this is the dense checks' decision, without
  // forming an N x N matrix.
  bool diagonal = true;
  for (Eigen::Index j = 0; j < a.matrix.outerSize() && diagonal; ++j) {
    for (SparseMatrix::InnerIterator it(a.matrix, j); it; ++it) {
      if (it.row() != j && it.value() != 0.0) {
        diagonal = false;
        break;
      }
    }
  }
  if (diagonal) {
    const double dmin = n > 0 ? a.matrix.diagonal().minCoeff() : 0.0;
    if (n <= options.dense_limit && (strict ? dmin <= tol : dmin < -tol)) {
      throw InputError(fmt::format(
          "Structure '{}': {} is not {}: {} {:.6g} (tolerance {:.3g}); {}", source, a.name, want,
          n <= kExactEigenLimit ? "smallest eigenvalue" : "LDL^T pivot", dmin, tol,
          strict ? "every DOF needs a positive mass (a massless DOF must be condensed out)"
                 : "check signs and units of the export"));
    }
    return;  // Above dense_limit a positive diagonal is positive definite (the sparse LLT's).
  }
  // Every diagonal entry is fine, so the coupling terms are at fault.
  const char* hint = strict ? "the diagonal masses are positive, so the off-diagonal (consistent "
                              "mass) terms are too large; check the element mass matrices and "
                              "the export"
                            : "check signs and units of the export";
  if (n <= options.dense_limit && SparseProvesDefinite(a.matrix, tol, strict)) return;
  if (n <= kExactEigenLimit) {
    const Eigen::MatrixXd dense(a.matrix);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(dense, Eigen::EigenvaluesOnly);
    const double lmin = eig.eigenvalues()(0);
    if (strict ? lmin <= tol : lmin < -tol) {
      throw InputError(fmt::format(
          "Structure '{}': {} is not {}: smallest eigenvalue {:.6g} (tolerance {:.3g}); {}", source,
          a.name, want, lmin, tol, hint));
    }
    return;
  }
  if (n <= options.dense_limit) {
    const Eigen::MatrixXd dense(a.matrix);
    Eigen::LDLT<Eigen::MatrixXd> ldlt(dense);
    const double dmin = ldlt.vectorD().minCoeff();
    if (ldlt.info() != Eigen::Success || (strict ? dmin <= tol : dmin < -tol)) {
      throw InputError(
          fmt::format("Structure '{}': {} is not {}: LDL^T pivot {:.6g} (tolerance {:.3g}); {}",
                      source, a.name, want, dmin, tol, hint));
    }
    return;
  }
  if (strict) {
    Eigen::SimplicialLLT<SparseMatrix> llt(a.matrix);
    if (llt.info() != Eigen::Success) {
      throw InputError(
          fmt::format("Structure '{}': {} is not positive definite: sparse Cholesky failed; {}",
                      source, a.name, hint));
    }
  }
  // Large K and D: decided by the modal solver's shifted factorisation.
}

}  // namespace

void ValidateStructure(const Structure& s, const ValidationOptions& options) {
  const std::string& source = s.source.empty() ? s.name : s.source;
  const Eigen::Index n = s.mass.rows();
  if (n == 0) throw InputError(fmt::format("Structure '{}': M is empty", source));
  auto check_shape = [&](const char* name, const SparseMatrix& a) {
    if (a.rows() != a.cols()) {
      throw InputError(fmt::format("Structure '{}': {} is {}x{}, expected a square matrix", source,
                                   name, a.rows(), a.cols()));
    }
    if (a.rows() != n) {
      throw InputError(fmt::format(
          "Structure '{}': dimension mismatch: {} is {}x{} but M is {}x{}; M, K and D must have "
          "one row and column per DOF of the same model",
          source, name, a.rows(), a.cols(), n, n));
    }
  };
  check_shape("M", s.mass);
  check_shape("K", s.stiffness);
  if (s.damping) check_shape("D", *s.damping);

  const Named m{"M", s.mass};
  const Named k{"K", s.stiffness};
  for (const Named& a : {m, k}) CheckFinite(a, source);
  if (s.damping) CheckFinite(Named{"D", *s.damping}, source);
  for (const Named& a : {m, k}) CheckSymmetric(a, source, options.symmetry_tolerance);
  if (s.damping) CheckSymmetric(Named{"D", *s.damping}, source, options.symmetry_tolerance);

  CheckDefinite(m, source, /*strict=*/true, options);
  CheckDefinite(k, source, /*strict=*/false, options);
  if (s.damping) CheckDefinite(Named{"D", *s.damping}, source, /*strict=*/false, options);

  const auto& dm = s.damping_model;
  for (size_t i = 0; i < dm.ratios.size(); ++i) {
    if (!std::isfinite(dm.ratios[i]) || dm.ratios[i] < 0.0) {
      throw InputError(fmt::format(
          "Structure '{}': modal damping ratio {} = {} must be finite and >= 0 (0.005 is 0.5%)",
          source, i + 1, dm.ratios[i]));
    }
  }
  if (dm.kind == DampingModel::Kind::kRayleigh &&
      (!(dm.alpha_per_s >= 0.0) || !(dm.beta_s >= 0.0))) {
    throw InputError(
        fmt::format("Structure '{}': Rayleigh coefficients alpha = {}, beta = {} must both be >= 0",
                    source, dm.alpha_per_s, dm.beta_s));
  }
}

}  // namespace dofc::model
