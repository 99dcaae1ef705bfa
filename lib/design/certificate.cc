#include "design/certificate.hpp"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/SparseCholesky>
#include <cmath>
#include <limits>

#include "design/closed_loop.hpp"
#include "model/structure_validator.hpp"
#include "sim/plant_state_space.hpp"

namespace dofc::design {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double MinEigenvalue(const Eigen::MatrixXd& a) {
  if (a.size() == 0) return INFINITY;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(a, Eigen::EigenvaluesOnly);
  return eig.eigenvalues()(0);
}

// Physical damping matrix for small N.
Eigen::MatrixXd DenseDamping(const model::Structure& s, const modal::ModalBasis& basis) {
  const auto& dm = s.damping_model;
  switch (dm.kind) {
    case model::DampingModel::Kind::kNone:
      return Eigen::MatrixXd::Zero(s.dof(), s.dof());
    case model::DampingModel::Kind::kRayleigh:
      return dm.alpha_per_s * Eigen::MatrixXd(s.mass) + dm.beta_s * Eigen::MatrixXd(s.stiffness);
    case model::DampingModel::Kind::kExplicit:
      return Eigen::MatrixXd(*s.damping);
    case model::DampingModel::Kind::kModal: {
      // D = M Phi diag(2 xi omega) Phi^T M (thesis eq. 2.40 solved for D).
      const Eigen::MatrixXd mphi = s.mass * basis.phi;
      Eigen::MatrixXd d = mphi * ModalDamping(s, basis) * mphi.transpose();
      return 0.5 * (d + d.transpose());
    }
  }
  return {};
}

// Scatters S^T C S into an N x N dense matrix.
void AddSelected(Eigen::MatrixXd& a, const std::vector<int>& stations, const Eigen::MatrixXd& c) {
  for (size_t i = 0; i < stations.size(); ++i) {
    for (size_t j = 0; j < stations.size(); ++j) {
      a(stations[i] - 1, stations[j] - 1) +=
          c(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j));
    }
  }
}

// Positive definiteness of diag(d) + Theta^T C Theta over all N modes, knowing only the first r:
// the quadratic form vanishes only on modes with d_j = 0 that Theta C Theta^T does not see.
Condition ModalDefinite(const char* name, const Eigen::VectorXd& d, bool tail_positive,
                        const Eigen::MatrixXd& theta, const Eigen::MatrixXd& c, double tol,
                        const char* what_zero) {
  Condition cond;
  cond.name = name;
  std::vector<Eigen::Index> zero;
  for (Eigen::Index j = 0; j < d.size(); ++j) {
    if (d(j) <= tol) zero.push_back(j);
  }
  if (!tail_positive) {
    cond.holds = false;
    cond.value = 0.0;
    cond.threshold = tol;
    cond.decided_by = fmt::format(
        "modes beyond the {} computed have zero {}; with rank-{} feedback the matrix is singular",
        d.size(), what_zero, c.rows());
    return cond;
  }
  cond.threshold = tol;
  if (zero.empty()) {
    cond.holds = true;
    cond.value = d.minCoeff();
    cond.decided_by = fmt::format("smallest modal {} (lower bound; feedback only adds)", what_zero);
    return cond;
  }
  Eigen::MatrixXd tz(theta.rows(), static_cast<Eigen::Index>(zero.size()));
  for (size_t k = 0; k < zero.size(); ++k) tz.col(static_cast<Eigen::Index>(k)) = theta.col(zero[k]);
  cond.value = MinEigenvalue(tz.transpose() * c * tz);
  cond.holds = cond.value > tol;
  cond.decided_by = fmt::format(
      "smallest eigenvalue of Theta_Z^T C Theta_Z on the {} modes with zero {}", zero.size(),
      what_zero);
  return cond;
}

}  // namespace

std::string Condition::Comparison() const {
  if (!std::isfinite(value)) return holds ? "holds" : "fails";
  const char* rel = holds ? (inclusive ? ">=" : ">") : (inclusive ? "<" : "<=");
  if (holds || (inclusive ? value < threshold : value <= threshold)) {
    return fmt::format("{:.6g} {} {:.3g}", value, rel, threshold);
  }
  // The value passes the comparison but another part of the condition (symmetry) failed.
  return fmt::format("{:.6g} (but see the reason)", value);
}

Certificate CheckCertificate(const model::Structure& s, const modal::ModalBasis& basis,
                             const std::vector<int>& stations, const Gains& gains,
                             double full_max_real_part) {
  Certificate cert;
  const double tol = 1e-12;
  auto psd = [&](const char* name, const Eigen::MatrixXd& c) {
    Condition cond;
    cond.name = name;
    const double asym = (c - c.transpose()).cwiseAbs().maxCoeff();
    cond.value = MinEigenvalue(0.5 * (c + c.transpose()));
    const double cmax = c.size() > 0 ? c.cwiseAbs().maxCoeff() : 0.0;
    const double cs = std::max(cmax, 1e-300);
    cond.threshold = -1e-12 * cmax;
    cond.inclusive = true;
    cond.holds = asym <= 1e-12 * cs && cond.value >= cond.threshold;
    cond.decided_by = "smallest eigenvalue of C (B = S^T C S has the eigenvalues of C and zeros)";
    if (cmax == 0.0) cond.decided_by = "C = 0 (no such feedback)";
    if (asym > 1e-12 * cs) {
      cond.decided_by = fmt::format("C is not symmetric: max |C - C^T| = {:.3g}", asym);
    }
    return cond;
  };
  cert.conditions.push_back(psd("B1 = S^T C1 S symmetric positive semidefinite", gains.rate));
  cert.conditions.push_back(psd("B2 = S^T C2 S symmetric positive semidefinite", gains.displacement));

  const Eigen::Index n_dof = s.dof();
  if (n_dof <= model::kExactEigenLimit && basis.complete) {
    Eigen::MatrixXd db = DenseDamping(s, basis);
    AddSelected(db, stations, gains.rate);
    Eigen::MatrixXd kb(s.stiffness);
    AddSelected(kb, stations, gains.displacement);
    const double dscale = std::max(db.cwiseAbs().maxCoeff(), 1e-300);
    const double kscale = std::max(kb.cwiseAbs().maxCoeff(), 1e-300);
    auto definite = [](const char* name, const Eigen::MatrixXd& a, double scale, const char* what) {
      Condition c;
      c.name = name;
      c.value = MinEigenvalue(a);
      c.threshold = 1e-10 * scale;
      c.holds = c.value > c.threshold;
      c.decided_by = fmt::format("smallest eigenvalue of {}; tolerance 1e-10 x its largest entry "
                                 "{:.3g}",
                                 what, scale);
      return c;
    };
    const Condition d = definite("D + B1 > 0", db, dscale, "D + B1");
    const Condition k = definite("K + B2 > 0", kb, kscale, "K + B2");
    cert.conditions.push_back(d);
    cert.conditions.push_back(k);
    cert.basis = fmt::format("Theorem 2.1 on the physical {}x{} matrices", n_dof, n_dof);
  } else {
    const Eigen::MatrixXd theta = StationRows(basis, stations);
    const Eigen::VectorXd w2 = basis.omega_rad_s.array().square();
    // D + B1.
    if (s.damping_model.kind == model::DampingModel::Kind::kExplicit) {
      model::SparseMatrix db = *s.damping;
      for (size_t i = 0; i < stations.size(); ++i) {
        for (size_t j = 0; j < stations.size(); ++j) {
          db.coeffRef(stations[i] - 1, stations[j] - 1) +=
              gains.rate(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j));
        }
      }
      Eigen::SimplicialLDLT<model::SparseMatrix> ldlt(db);
      Condition d;
      d.name = "D + B1 > 0";
      d.holds = ldlt.info() == Eigen::Success && ldlt.vectorD().minCoeff() > 0.0;
      d.value = ldlt.info() == Eigen::Success ? ldlt.vectorD().minCoeff() : kNaN;
      d.decided_by = "smallest pivot of the sparse LDL^T factorisation of D + B1";
      cert.conditions.push_back(d);
    } else {
      const Eigen::VectorXd dm = sim::ModalDampingDiagonal(s, basis);  // not explicit here
      const auto& model = s.damping_model;
      const bool tail = basis.complete ||
                        (model.kind == model::DampingModel::Kind::kModal &&
                         model.RatioOfMode(basis.count()) > 0.0) ||
                        (model.kind == model::DampingModel::Kind::kRayleigh &&
                         (model.alpha_per_s > 0.0 || model.beta_s > 0.0));
      cert.conditions.push_back(ModalDefinite("D + B1 > 0", dm, tail, theta, gains.rate,
                                              tol * std::max(1.0, dm.cwiseAbs().maxCoeff()),
                                              "damping 2 xi omega"));
    }
    // K + B2: zero only on rigid-body modes, which are the lowest and must all be computed.
    const bool rigid_all_found = basis.complete || basis.rigid_modes < basis.count();
    cert.conditions.push_back(ModalDefinite("K + B2 > 0", w2, rigid_all_found, theta,
                                            gains.displacement,
                                            tol * std::max(1.0, w2.maxCoeff()), "stiffness omega^2"));
    cert.basis = fmt::format(
        "Theorem 2.1 decided exactly in modal coordinates of the {} computed modes (N = {})",
        basis.count(), n_dof);
  }
  cert.theorem_2_1 = true;
  for (const auto& c : cert.conditions) cert.theorem_2_1 = cert.theorem_2_1 && c.holds;
  cert.stable = cert.theorem_2_1;
  if (!cert.theorem_2_1) {
    const bool only_damping_fails = cert.conditions[0].holds && cert.conditions[1].holds &&
                                    !cert.conditions[2].holds && cert.conditions[3].holds;
    if (only_damping_fails && basis.complete && std::isfinite(full_max_real_part)) {
      // D + B1 is only semidefinite (e.g. an undamped structure): Theorem 2.1 does not apply,
      // but with every mode in the model the eigenvalues decide (LaSalle).
      // Say what D + B1 is, from its number: positive but under the tolerance, semidefinite to
      // rounding, or indefinite.
      const Condition& d = cert.conditions[2];
      const std::string what =
          !std::isfinite(d.value) ? "D + B1 could not be shown positive definite"
          : d.value > 0.0
              ? fmt::format("D + B1's smallest eigenvalue {:.3g} is positive but not above the "
                            "tolerance {:.3g}, so positive definiteness is not certified in "
                            "double precision",
                            d.value, d.threshold)
          : d.value >= -std::abs(d.threshold) ? "D + B1 is only semidefinite"
                                              : "D + B1 is indefinite";
      cert.stable = full_max_real_part < 0.0;
      cert.basis += fmt::format(
          "; Theorem 2.1 does not apply ({}), so the verdict is the eigenvalue test of the full "
          "closed loop: max Re(lambda) = {:.6g}",
          what, full_max_real_part);
    }
  }
  return cert;
}

}  // namespace dofc::design
