#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <optional>
#include <string>
#include <vector>

namespace dofc::model {

/// Column-major sparse matrix used for all structural matrices.
using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

/// How the structure dissipates energy before any control is applied.
struct DampingModel {
  enum class Kind {
    kNone,      ///< D = 0.
    kModal,     ///< Classical normal modes: Phi^T D Phi = diag(2 xi_i omega_i) (thesis eq. 2.40).
    kRayleigh,  ///< D = alpha M + beta K.
    kExplicit,  ///< D given as a matrix (Structure::damping).
  };
  Kind kind = Kind::kNone;
  /// Modal damping ratios (kModal): one entry applies to every mode; k entries to modes 1..k,
  /// and the last entry to every mode after k.
  std::vector<double> ratios;
  double alpha_per_s = 0.0;  ///< Rayleigh mass coefficient [1/s].
  double beta_s = 0.0;       ///< Rayleigh stiffness coefficient [s].

  /// Modal damping ratio of mode `mode` (0-based) for kModal; 0 otherwise.
  double RatioOfMode(Eigen::Index mode) const;
};

/// A discrete structure M y'' + D y' + K y = f with N degrees of freedom.
/// M, K (and D when explicit) are N x N, symmetric, stored in full (both triangles).
struct Structure {
  std::string name;
  std::string source;  ///< Where it came from (file names or generator), for messages.
  SparseMatrix mass;
  SparseMatrix stiffness;
  std::optional<SparseMatrix> damping;  ///< Set iff damping_model.kind == kExplicit.
  DampingModel damping_model;

  Eigen::Index dof() const { return mass.rows(); }
};

}  // namespace dofc::model
