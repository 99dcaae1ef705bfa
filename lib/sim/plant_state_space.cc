#include "sim/plant_state_space.hpp"

#include <Eigen/Cholesky>

namespace dofc::sim {

Eigen::VectorXd ModalDampingDiagonal(const model::Structure& s, const modal::ModalBasis& basis) {
  const Eigen::Index r = basis.count();
  const auto& w = basis.omega_rad_s;
  const auto& dm = s.damping_model;
  switch (dm.kind) {
    case model::DampingModel::Kind::kModal: {
      Eigen::VectorXd d(r);
      for (Eigen::Index j = 0; j < r; ++j) d(j) = 2.0 * dm.RatioOfMode(j) * w(j);
      return d;
    }
    case model::DampingModel::Kind::kRayleigh:
      return (dm.alpha_per_s + dm.beta_s * w.array().square()).matrix();
    case model::DampingModel::Kind::kNone:
    case model::DampingModel::Kind::kExplicit:
      break;
  }
  return Eigen::VectorXd::Zero(r);
}

Eigen::MatrixXd ModalDampingMatrix(const model::Structure& s, const modal::ModalBasis& basis) {
  if (s.damping_model.kind == model::DampingModel::Kind::kExplicit) {
    Eigen::MatrixXd d = basis.phi.transpose() * (*s.damping * basis.phi);
    return 0.5 * (d + d.transpose());
  }
  return ModalDampingDiagonal(s, basis).asDiagonal();
}

PlantStateSpace BuildPlant(const model::Structure& structure, const modal::ModalBasis& basis,
                           const std::vector<int>& stations, const PlantOptions& options,
                           Eigen::Index modes) {
  const Eigen::Index r = modes < 0 ? basis.count() : std::min(modes, basis.count());
  const auto n = static_cast<Eigen::Index>(stations.size());
  PlantStateSpace p;
  p.modes = r;
  p.pairs = n;
  p.theta.resize(n, r);
  for (Eigen::Index i = 0; i < n; ++i) {
    p.theta.row(i) = basis.phi.row(stations[static_cast<size_t>(i)] - 1).head(r);
  }
  modal::ModalBasis head;
  const modal::ModalBasis* b = &basis;
  if (r < basis.count()) {
    head.phi = basis.phi.leftCols(r);
    head.omega_rad_s = basis.omega_rad_s.head(r);
    b = &head;
  }
  // Modal mass with the pair masses (Phi^T (M + m S^T S) Phi), damping and stiffness.
  // Without pair masses the modal mass is I: its inverse and the products with it are exact, so
  // they are skipped (O(r^3) for a 400-mode model) with the same result to the bit.
  const bool unit_mass = options.pair_mass_kg == 0.0;
  Eigen::MatrixXd minv;
  if (!unit_mass) {
    const Eigen::MatrixXd mm =
        Eigen::MatrixXd::Identity(r, r) + options.pair_mass_kg * p.theta.transpose() * p.theta;
    minv = mm.llt().solve(Eigen::MatrixXd::Identity(r, r));
  }
  const Eigen::MatrixXd dm = ModalDampingMatrix(structure, *b);
  const Eigen::VectorXd w2 = b->omega_rad_s.array().square();

  const Eigen::Index nz = options.has_lag() ? n : 0;
  const Eigen::Index na = options.has_actuator() ? 2 * n : 0;
  const Eigen::Index dim = 2 * r + nz + na;
  p.a = Eigen::MatrixXd::Zero(dim, dim);
  p.b = Eigen::MatrixXd::Zero(dim, n);
  p.c_rate = Eigen::MatrixXd::Zero(n, dim);
  p.c_disp = Eigen::MatrixXd::Zero(n, dim);
  p.f = Eigen::MatrixXd::Zero(n, dim);
  p.f_in = Eigen::MatrixXd::Zero(n, n);
  const Eigen::Index iq = 0, iv = r;
  p.a.block(iq, iv, r, r).setIdentity();
  if (unit_mass) {
    p.a.block(iv, iq, r, r).diagonal() = -w2;
    p.a.block(iv, iv, r, r) = -dm;
  } else {
    p.a.block(iv, iq, r, r) = -minv * w2.asDiagonal();
    p.a.block(iv, iv, r, r) = -minv * dm;
  }
  const Eigen::MatrixXd force_to_accel =
      unit_mass ? Eigen::MatrixXd(p.theta.transpose())
                : Eigen::MatrixXd(minv * p.theta.transpose());  // r x n
  p.c_disp.block(0, iq, n, r) = p.theta;
  if (options.has_lag()) {
    p.lag_offset = 2 * r;
    const double beta = options.sensor_lag_beta_per_s;
    p.a.block(p.lag_offset, iv, n, r) = beta * p.theta;
    p.a.block(p.lag_offset, p.lag_offset, n, n) = -beta * Eigen::MatrixXd::Identity(n, n);
    p.c_rate.block(0, p.lag_offset, n, n).setIdentity();
  } else {
    p.c_rate.block(0, iv, n, r) = p.theta;
  }
  if (options.has_actuator()) {
    const Eigen::Index iu = 2 * r + nz;
    const Eigen::Index iud = iu + n;
    p.actuator_offset = iu;
    p.a.block(iv, iu, r, n) = force_to_accel;
    p.a.block(iu, iud, n, n).setIdentity();
    p.a.block(iud, iu, n, n) = -options.actuator_beta2_per_s2 * Eigen::MatrixXd::Identity(n, n);
    p.a.block(iud, iud, n, n) = -options.actuator_beta1_per_s * Eigen::MatrixXd::Identity(n, n);
    p.b.block(iud, 0, n, n) = options.actuator_beta2_per_s2 * Eigen::MatrixXd::Identity(n, n);
    p.f.block(0, iu, n, n).setIdentity();
  } else {
    p.b.block(iv, 0, r, n) = force_to_accel;
    p.f_in.setIdentity();
  }
  return p;
}

double ModalEnergy(const Eigen::VectorXd& omega, const Eigen::VectorXd& state) {
  const Eigen::Index r = omega.size();
  return (omega.array().square() * state.head(r).array().square()).sum() +
         state.segment(r, r).squaredNorm();
}

}  // namespace dofc::sim
