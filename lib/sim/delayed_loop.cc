#include "sim/delayed_loop.hpp"

#include <fmt/format.h>

#include <stdexcept>

namespace dofc::sim {

DelayedDofcLaw::DelayedDofcLaw(Eigen::MatrixXd c1, Eigen::MatrixXd c2, Eigen::MatrixXi delays,
                               int max_age_steps)
    : c1_(std::move(c1)), c2_(std::move(c2)), delays_(std::move(delays)), max_age_(max_age_steps) {
  const Eigen::Index n = c1_.rows();
  if (c1_.cols() != n || c2_.rows() != n || c2_.cols() != n || delays_.rows() != n ||
      delays_.cols() != n) {
    throw std::invalid_argument(fmt::format(
        "DelayedDofcLaw: C1 is {}x{}, C2 {}x{}, delays {}x{}; expected all n x n", c1_.rows(),
        c1_.cols(), c2_.rows(), c2_.cols(), delays_.rows(), delays_.cols()));
  }
  if (n > 0 && delays_.minCoeff() < 0) {
    throw std::invalid_argument(
        fmt::format("DelayedDofcLaw: delay {} < 0 periods", delays_.minCoeff()));
  }
  depth_ = n > 0 ? delays_.maxCoeff() : 0;
  rate_hist_.assign(static_cast<size_t>(depth_) + 1, Eigen::VectorXd::Zero(n));
  disp_hist_ = rate_hist_;
}

void DelayedDofcLaw::Command(const Eigen::VectorXd& rate, const Eigen::VectorXd& displacement,
                             Eigen::VectorXd& u) {
  const auto slots = static_cast<int64_t>(depth_) + 1;
  const auto now = static_cast<size_t>(k_ % slots);
  rate_hist_[now] = rate;
  disp_hist_[now] = displacement;
  const Eigen::Index n = c1_.rows();
  for (Eigen::Index i = 0; i < n; ++i) {
    double rate_sum = 0.0;
    double disp_sum = 0.0;
    for (Eigen::Index j = 0; j < n; ++j) {
      const int d = delays_(i, j);
      if (k_ < d || d > max_age_) continue;
      const auto slot = static_cast<size_t>((k_ - d) % slots);
      rate_sum += c1_(i, j) * rate_hist_[slot](j);
      disp_sum += c2_(i, j) * disp_hist_[slot](j);
    }
    u(i) = -(rate_sum + disp_sum);
  }
  ++k_;
}

Eigen::MatrixXd DelayedLoopMatrix(const DiscretePlant& plant, const Eigen::MatrixXd& c1,
                                  const Eigen::MatrixXd& c2, const Eigen::MatrixXi& delays,
                                  int max_age_steps) {
  const Eigen::Index dim = plant.state().size();
  const Eigen::Index n = plant.pairs();
  const auto& p = plant.continuous();
  const int dmax = n > 0 ? delays.maxCoeff() : 0;
  const Eigen::Index big = dim + static_cast<Eigen::Index>(dmax) * 2 * n;
  Eigen::MatrixXd f = Eigen::MatrixXd::Zero(big, big);
  f.topLeftCorner(dim, dim) = plant.ad();
  // u_k = -sum_j [C1(i,j) z1_j(k-d) + C2(i,j) z2_j(k-d)]: from x_k (d = 0) or a history slot.
  Eigen::MatrixXd law = Eigen::MatrixXd::Zero(n, big);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < n; ++j) {
      const int d = delays(i, j);
      if (d > max_age_steps) continue;
      if (d == 0) {
        law.block(i, 0, 1, dim) -= c1(i, j) * p.c_rate.row(j) + c2(i, j) * p.c_disp.row(j);
      } else {
        const Eigen::Index slot = dim + (d - 1) * 2 * n;  // z_{k-d}
        law(i, slot + j) -= c1(i, j);
        law(i, slot + n + j) -= c2(i, j);
      }
    }
  }
  f.topRows(dim) += plant.bd() * law;
  if (dmax > 0) {
    // z_k enters the first slot; older ones shift down.
    f.block(dim, 0, n, dim) = p.c_rate;
    f.block(dim + n, 0, n, dim) = p.c_disp;
    for (int l = 1; l < dmax; ++l) {
      f.block(dim + l * 2 * n, dim + (l - 1) * 2 * n, 2 * n, 2 * n).setIdentity();
    }
  }
  return f;
}

}  // namespace dofc::sim
