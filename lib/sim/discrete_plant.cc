#include "sim/discrete_plant.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <unsupported/Eigen/MatrixFunctions>

#include "model/input_error.hpp"

namespace dofc::sim {

DiscretePlant::DiscretePlant(PlantStateSpace plant, double period_s, double saturation_n)
    : plant_(std::move(plant)), period_s_(period_s), saturation_n_(saturation_n) {
  if (!(period_s > 0.0)) throw std::invalid_argument("DiscretePlant: period must be > 0");
  const Eigen::Index dim = plant_.dim();
  const Eigen::Index n = plant_.pairs;
  Eigen::MatrixXd aug = Eigen::MatrixXd::Zero(dim + n, dim + n);
  aug.topLeftCorner(dim, dim) = plant_.a * period_s;
  aug.topRightCorner(dim, n) = plant_.b * period_s;
  const Eigen::MatrixXd e = aug.exp();
  ad_ = e.topLeftCorner(dim, dim);
  bd_ = e.topRightCorner(dim, n);
  const Eigen::Index nonzeros = (ad_.array() != 0.0).count();
  if (static_cast<double>(nonzeros) <= kSparseAdDensity * static_cast<double>(ad_.size())) {
    ad_sparse_ = ad_.sparseView(0.0, 0.0);  // keeps every entry that is not exactly zero
    ad_sparse_.makeCompressed();
    sparse_ad_ = true;
  }
  x_ = Eigen::VectorXd::Zero(dim);
  next_ = Eigen::VectorXd::Zero(dim);
  held_ = Eigen::VectorXd::Zero(n);
  force_ = Eigen::VectorXd::Zero(n);
}

void DiscretePlant::Reset(const Eigen::VectorXd& x, int64_t step) {
  x_ = x;
  step_ = step;
}

void DiscretePlant::Outputs(Eigen::VectorXd& rate, Eigen::VectorXd& displacement) const {
  rate.noalias() = plant_.c_rate * x_;
  displacement.noalias() = plant_.c_disp * x_;
}

int DiscretePlant::Step(const Eigen::VectorXd& command) {
  int clipped = 0;
  for (Eigen::Index i = 0; i < held_.size(); ++i) {
    double u = command(i);
    if (saturation_n_ > 0.0 && std::abs(u) > saturation_n_) {
      u = std::clamp(u, -saturation_n_, saturation_n_);
      ++clipped;
    }
    held_(i) = u;
  }
  force_.noalias() = plant_.f * x_;
  force_.noalias() += plant_.f_in * held_;
  if (sparse_ad_) {
    next_.noalias() = ad_sparse_ * x_;
  } else {
    next_.noalias() = ad_ * x_;
  }
  next_.noalias() += bd_ * held_;
  x_.swap(next_);
  ++step_;
  return clipped;
}

Eigen::VectorXd InitialModalState(const PlantStateSpace& plant, const Eigen::VectorXd& omega,
                                  const std::vector<double>& displacement,
                                  const std::vector<double>& velocity, bool thesis_step) {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(plant.dim());
  const Eigen::Index r = plant.modes;
  if (thesis_step) {
    for (Eigen::Index i = 0; i < r; ++i) {
      x(i) = omega(i) > 0.0 ? omega(0) * omega(0) / (omega(i) * omega(i)) : 0.0;
    }
  }
  for (size_t i = 0; i < displacement.size() && static_cast<Eigen::Index>(i) < r; ++i) {
    x(static_cast<Eigen::Index>(i)) = displacement[i];
  }
  for (size_t i = 0; i < velocity.size() && static_cast<Eigen::Index>(i) < r; ++i) {
    x(r + static_cast<Eigen::Index>(i)) = velocity[i];
  }
  // A lagged rate sensor starts at the true rate (eq. 2.19 with matched initial conditions).
  if (plant.lag_offset >= 0) {
    x.segment(plant.lag_offset, plant.pairs) = plant.theta * x.segment(r, r);
  }
  return x;
}

Eigen::VectorXd ModalCoordinatesOf(const model::Structure& structure,
                                   const modal::ModalBasis& basis, const PlantStateSpace& plant,
                                   const std::vector<int>& stations, double pair_mass_kg,
                                   const std::vector<DofValue>& field) {
  const Eigen::Index r = plant.modes;
  const Eigen::Index big_n = structure.dof();
  Eigen::VectorXd u = Eigen::VectorXd::Zero(big_n);
  for (const auto& e : field) u(e.dof - 1) += e.value;
  const Eigen::MatrixXd phi = basis.phi.leftCols(r);
  // Phi_r^T M_p u and Phi_r^T M_p Phi_r = I + m Theta^T Theta (mass-normalised modes).
  Eigen::VectorXd rhs = phi.transpose() * (structure.mass * u);
  Eigen::MatrixXd mm = Eigen::MatrixXd::Identity(r, r);
  if (pair_mass_kg > 0.0) {
    Eigen::VectorXd su(static_cast<Eigen::Index>(stations.size()));
    for (size_t i = 0; i < stations.size(); ++i) {
      su(static_cast<Eigen::Index>(i)) = u(stations[i] - 1);
    }
    rhs += pair_mass_kg * plant.theta.transpose() * su;
    mm += pair_mass_kg * plant.theta.transpose() * plant.theta;
  }
  return mm.llt().solve(rhs);
}

Eigen::VectorXd StaticDeflectionOf(const modal::ModalBasis& basis, const PlantStateSpace& plant,
                                   const std::vector<DofValue>& loads) {
  const Eigen::Index r = plant.modes;
  Eigen::VectorXd q = Eigen::VectorXd::Zero(r);
  double fmax = 0.0;
  for (const auto& e : loads) fmax = std::max(fmax, std::abs(e.value));
  for (Eigen::Index i = 0; i < r; ++i) {
    double g = 0.0;  // phi_i^T f
    for (const auto& e : loads) g += basis.phi(e.dof - 1, i) * e.value;
    const double w = basis.omega_rad_s(i);
    if (w > 0.0) {
      q(i) = g / (w * w);
    } else if (std::abs(g) > 1e-12 * std::max(fmax, 1e-300)) {
      throw model::InputError(fmt::format(
          "the load has a component phi_{}^T f = {:.6g} N on rigid-body mode {} (omega = 0): a "
          "structure free to move has no static deflection under it; balance the loads (zero "
          "resultant) or support the structure",
          i + 1, g, i + 1));
    }
  }
  return q;
}

Eigen::VectorXd InitialPlantState(const PlantStateSpace& plant, const model::Structure& structure,
                                  const modal::ModalBasis& basis, const std::vector<int>& stations,
                                  double pair_mass_kg,
                                  const std::vector<double>& modal_displacement,
                                  const std::vector<double>& modal_velocity, bool thesis_step,
                                  const PhysicalInitial& physical) {
  Eigen::VectorXd x =
      InitialModalState(plant, basis.omega_rad_s, modal_displacement, modal_velocity, thesis_step);
  if (physical.empty()) return x;
  const Eigen::Index r = plant.modes;
  if (!physical.displacement.empty()) {
    x.head(r) +=
        ModalCoordinatesOf(structure, basis, plant, stations, pair_mass_kg, physical.displacement);
  }
  if (!physical.static_load.empty())
    x.head(r) += StaticDeflectionOf(basis, plant, physical.static_load);
  if (!physical.velocity.empty()) {
    x.segment(r, r) +=
        ModalCoordinatesOf(structure, basis, plant, stations, pair_mass_kg, physical.velocity);
  }
  if (plant.lag_offset >= 0)
    x.segment(plant.lag_offset, plant.pairs) = plant.theta * x.segment(r, r);
  return x;
}

Eigen::VectorXd PhysicalDisplacement(const modal::ModalBasis& basis, const PlantStateSpace& plant,
                                     const Eigen::VectorXd& x) {
  return basis.phi.leftCols(plant.modes) * x.head(plant.modes);
}

void DofcCommand(const Eigen::MatrixXd& c1, const Eigen::MatrixXd& c2, const Eigen::VectorXd& rate,
                 const Eigen::VectorXd& displacement, Eigen::VectorXd& u) {
  const Eigen::Index n = u.size();
  for (Eigen::Index i = 0; i < n; ++i) {
    double rate_sum = 0.0;
    double disp_sum = 0.0;
    for (Eigen::Index j = 0; j < n; ++j) {
      rate_sum += c1(i, j) * rate(j);
      disp_sum += c2(i, j) * displacement(j);
    }
    u(i) = -(rate_sum + disp_sum);
  }
}

LoopRun SimulateSampledLoop(DiscretePlant plant, const Eigen::MatrixXd& c1,
                            const Eigen::MatrixXd& c2, Eigen::Index steps, int delay_steps) {
  const Eigen::Index n = plant.pairs();
  LoopRun run;
  run.states.resize(plant.state().size(), steps + 1);
  run.commands.resize(n, steps);
  std::vector<Eigen::VectorXd> pending(static_cast<size_t>(delay_steps) + 1,
                                       Eigen::VectorXd::Zero(n));
  Eigen::VectorXd rate(n), disp(n), u(n);
  for (Eigen::Index k = 0; k < steps; ++k) {
    run.states.col(k) = plant.state();
    plant.Outputs(rate, disp);
    DofcCommand(c1, c2, rate, disp, u);
    pending[static_cast<size_t>(k % (delay_steps + 1))] = u;
    const Eigen::VectorXd& applied =
        k >= delay_steps ? pending[static_cast<size_t>((k - delay_steps) % (delay_steps + 1))]
                         : Eigen::VectorXd::Zero(n).eval();
    run.commands.col(k) = applied;
    plant.Step(applied);
  }
  run.states.col(steps) = plant.state();
  return run;
}

Eigen::MatrixXd SampledLoopMatrix(const DiscretePlant& plant, const Eigen::MatrixXd& c1,
                                  const Eigen::MatrixXd& c2, int delay_steps) {
  const Eigen::Index dim = plant.state().size();
  const Eigen::Index n = plant.pairs();
  const auto& p = plant.continuous();
  const Eigen::MatrixXd law = -(c1 * p.c_rate + c2 * p.c_disp);  // n x dim: c_k = law x_k
  if (delay_steps == 0) return plant.ad() + plant.bd() * law;
  const Eigen::Index d = delay_steps;
  Eigen::MatrixXd f = Eigen::MatrixXd::Zero(dim + d * n, dim + d * n);
  f.topLeftCorner(dim, dim) = plant.ad();
  f.block(0, dim + (d - 1) * n, dim, n) = plant.bd();      // applies c_{k-d}
  f.block(dim, 0, n, dim) = law;                            // c_k enters the first slot
  for (Eigen::Index j = 1; j < d; ++j) {
    f.block(dim + j * n, dim + (j - 1) * n, n, n).setIdentity();  // shift
  }
  return f;
}

}  // namespace dofc::sim
