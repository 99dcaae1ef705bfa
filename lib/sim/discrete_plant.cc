#include "sim/discrete_plant.hpp"

#include <unsupported/Eigen/MatrixFunctions>

#include <algorithm>
#include <stdexcept>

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
