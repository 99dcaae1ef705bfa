#include "design/closed_loop.hpp"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace dofc::design {

Eigen::MatrixXd ModalDamping(const model::Structure& s, const modal::ModalBasis& basis) {
  const Eigen::Index r = basis.count();
  const auto& w = basis.omega_rad_s;
  const auto& dm = s.damping_model;
  switch (dm.kind) {
    case model::DampingModel::Kind::kNone:
      return Eigen::MatrixXd::Zero(r, r);
    case model::DampingModel::Kind::kModal: {
      Eigen::VectorXd d(r);
      for (Eigen::Index j = 0; j < r; ++j) d(j) = 2.0 * dm.RatioOfMode(j) * w(j);
      return d.asDiagonal();
    }
    case model::DampingModel::Kind::kRayleigh: {
      const Eigen::VectorXd d =
          (dm.alpha_per_s + dm.beta_s * w.array().square()).matrix();
      return d.asDiagonal();
    }
    case model::DampingModel::Kind::kExplicit: {
      Eigen::MatrixXd d = basis.phi.transpose() * (*s.damping * basis.phi);
      return 0.5 * (d + d.transpose());
    }
  }
  return Eigen::MatrixXd::Zero(r, r);
}

ClosedLoop AnalyseClosedLoop(const model::Structure& structure, const modal::ModalBasis& basis,
                             const std::vector<int>& stations, const Gains& gains,
                             const ClosedLoopOptions& options) {
  const auto n = static_cast<Eigen::Index>(stations.size());
  Eigen::Index r = basis.count();
  const bool full = basis.complete && structure.dof() <= options.full_limit;
  if (basis.complete && !full) r = std::min<Eigen::Index>(r, options.full_limit);
  const modal::ModalBasis* b = &basis;
  modal::ModalBasis trimmed;
  if (r < basis.count()) {
    trimmed = basis;
    trimmed.phi = basis.phi.leftCols(r);
    trimmed.omega_rad_s = basis.omega_rad_s.head(r);
    trimmed.complete = false;
    b = &trimmed;
  }
  const Eigen::MatrixXd theta = StationRows(*b, stations);  // n x r
  const Eigen::MatrixXd mm =
      Eigen::MatrixXd::Identity(r, r) + options.pair_mass_kg * theta.transpose() * theta;
  const Eigen::MatrixXd dm = ModalDamping(structure, *b);
  const Eigen::MatrixXd km = b->omega_rad_s.array().square().matrix().asDiagonal();
  const Eigen::MatrixXd minv = mm.inverse();  // r x r, SPD

  const bool lag = options.sensor_lag_beta_per_s > 0.0;
  const bool act = options.actuator.enabled();
  const Eigen::Index nz = lag ? n : 0;
  const Eigen::Index na = act ? 2 * n : 0;
  const Eigen::Index dim = 2 * r + nz + na;
  // State x = [q, q', z1 (lag), a, a' (actuator)], where a = u (plain) or a = epsilon =
  // u + C1 z1 + C2 z2 (compensated, eq. 2.29).
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(dim, dim);
  const Eigen::Index iq = 0, iv = r, iz = 2 * r, ia = 2 * r + nz, iad = ia + n;
  a.block(iq, iv, r, r).setIdentity();
  // Plant: q'' = M^{-1} (-D q' - K q + Theta^T u).
  a.block(iv, iq, r, r) = -minv * km;
  a.block(iv, iv, r, r) = -minv * dm;
  const Eigen::MatrixXd f = minv * theta.transpose();  // r x n, force input
  // z1 as a function of the state: Theta q' (no lag) or the lag state.
  // The control law's contribution -C1 z1 - C2 Theta q enters through u.
  auto add_law = [&](Eigen::Index row, Eigen::Index rows, const Eigen::MatrixXd& g) {
    // adds g * (-C1 z1 - C2 Theta q) into rows [row, row + rows)
    a.block(row, iq, rows, r) += -g * gains.displacement * theta;
    if (lag) {
      a.block(row, iz, rows, n) += -g * gains.rate;
    } else {
      a.block(row, iv, rows, r) += -g * gains.rate * theta;
    }
  };
  if (lag) {
    const double beta = options.sensor_lag_beta_per_s;
    a.block(iz, iv, n, r) = beta * theta;
    a.block(iz, iz, n, n) = -beta * Eigen::MatrixXd::Identity(n, n);
  }
  if (!act) {
    add_law(iv, r, f);
  } else {
    const double b1 = options.actuator.beta1_per_s;
    const double b2 = options.actuator.beta2_per_s2;
    a.block(ia, iad, n, n).setIdentity();
    a.block(iad, ia, n, n) = -b2 * Eigen::MatrixXd::Identity(n, n);
    a.block(iad, iad, n, n) = -b1 * Eigen::MatrixXd::Identity(n, n);
    if (options.actuator.compensated) {
      // u = epsilon - C1 z1 - C2 Theta q; epsilon obeys its own homogeneous dynamics.
      a.block(iv, ia, r, n) = f;
      add_law(iv, r, f);
    } else {
      // Plant force is the actuator state u; its input is the DOFC command.
      a.block(iv, ia, r, n) = f;
      add_law(iad, n, b2 * Eigen::MatrixXd::Identity(n, n));
    }
  }

  Eigen::EigenSolver<Eigen::MatrixXd> eig(a, /*computeEigenvectors=*/false);
  ClosedLoop out;
  out.modes_used = r;
  out.states = dim;
  out.reduced = r < structure.dof();
  out.max_real_part = -INFINITY;
  for (Eigen::Index i = 0; i < dim; ++i) {
    const std::complex<double> l = eig.eigenvalues()(i);
    out.max_real_part = std::max(out.max_real_part, l.real());
    const double mag = std::abs(l);
    const bool is_real = std::abs(l.imag()) <= 1e-12 * std::max(1.0, mag);
    if (!is_real && l.imag() < 0.0) continue;  // list each conjugate pair once
    ClosedLoopPole p;
    p.lambda = is_real ? std::complex<double>(l.real(), 0.0) : l;
    p.real = is_real;
    p.frequency_rad_s = mag;
    p.damping_ratio = mag > 0.0 ? -l.real() / mag : 0.0;
    out.poles.push_back(p);
  }
  std::sort(out.poles.begin(), out.poles.end(), [](const auto& x, const auto& y) {
    return x.frequency_rad_s < y.frequency_rad_s;
  });
  std::string extras;
  if (options.pair_mass_kg > 0.0) extras += fmt::format(", pair mass {:g} kg", options.pair_mass_kg);
  if (lag) extras += fmt::format(", rate-sensor lag beta {:g} 1/s", options.sensor_lag_beta_per_s);
  if (act) {
    extras += fmt::format(", actuator beta1 {:g} beta2 {:g}{}", options.actuator.beta1_per_s,
                          options.actuator.beta2_per_s2,
                          options.actuator.compensated ? " (compensated, eq. 2.28)" : "");
  }
  out.model = out.reduced
                  ? fmt::format("reduced model: lowest {} of {} modes{}", r, structure.dof(), extras)
                  : fmt::format("full model: all {} modes{}", r, extras);
  return out;
}

}  // namespace dofc::design
