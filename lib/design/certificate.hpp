#pragma once

#include <string>
#include <vector>

#include "design/gain_synthesis.hpp"
#include "model/structure.hpp"

namespace dofc::design {

/// One hypothesis of Theorem 2.1 and the number that decides it.
struct Condition {
  std::string name;        ///< e.g. "D + B1 > 0".
  bool holds = false;
  double value = 0.0;      ///< The deciding eigenvalue (NaN when decided by a factorisation).
  /// `holds` means value > threshold (or >= when `inclusive`): the numerical tolerance the value
  /// is compared with (relative to the matrix's entries), so a small positive value can fail.
  double threshold = 0.0;
  bool inclusive = false;
  std::string decided_by;  ///< What `value` is, e.g. "smallest eigenvalue of D + B1".
  /// "PASS value > threshold" / "FAIL value <= threshold": the comparison that decided, in words
  /// that agree with the numbers shown.
  std::string Comparison() const;
};

/// Stability certificate of the closed loop M y'' + (D + B1) y' + (K + B2) y = 0.
struct Certificate {
  /// Theorem 2.1 holds: B1, B2 symmetric PSD, D + B1 > 0, K + B2 > 0. Asymptotic stability then
  /// holds for any N (no spillover instability), and with the lag/actuator/mass extensions of
  /// Theorems 2.3-2.5.
  bool theorem_2_1 = false;
  /// The overall verdict: theorem_2_1, or, when D + B1 is only semidefinite and every mode is in
  /// the model, the exact eigenvalue test of the full closed loop.
  bool stable = false;
  std::string basis;  ///< How the verdict was reached.
  std::vector<Condition> conditions;
};

/// Checks Theorem 2.1 for `gains` at `stations`.
/// For N <= kExactEigenLimit the values are eigenvalues of the physical matrices; above it the
/// positive-definiteness conditions are decided exactly in modal coordinates (classical damping):
/// Phi^T (D + B1) Phi = diag(2 xi omega) + Theta^T C1 Theta is positive definite iff it is on the
/// modes whose modal damping is zero, all of which must be among the computed ones (likewise
/// K + B2 on the rigid-body modes); an explicit sparse D is decided by a sparse Cholesky of D + B1.
/// `full_max_real_part` is the largest real part of the full closed loop's eigenvalues when they
/// are known (NaN otherwise).
Certificate CheckCertificate(const model::Structure& structure, const modal::ModalBasis& basis,
                             const std::vector<int>& stations, const Gains& gains,
                             double full_max_real_part);

}  // namespace dofc::design
