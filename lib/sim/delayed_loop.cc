#include "sim/delayed_loop.hpp"

#include <algorithm>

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

DelayLayout LayoutOfDelays(const Eigen::MatrixXi& delays, int max_age_steps) {
  // Split each pair's delays into a command part b_i (the smallest of its row, applied to its
  // command) and an output part e_ij = D_ij - b_i (a history of the outputs): the same loop,
  // and for a pure command delay d the order is dim + n d instead of dim + 2 n d. Whichever
  // representation is smaller is built.
  const Eigen::Index n = delays.rows();
  DelayLayout l;
  l.command_delay.assign(static_cast<size_t>(n), 0);
  int dmax = 0, emax = 0, bsum = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    int lo = -1;
    for (Eigen::Index j = 0; j < n; ++j) {
      const int d = delays(i, j);
      if (d > max_age_steps) continue;
      dmax = std::max(dmax, d);
      lo = lo < 0 ? d : std::min(lo, d);
    }
    l.command_delay[static_cast<size_t>(i)] = std::max(lo, 0);
    bsum += l.command_delay[static_cast<size_t>(i)];
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < n; ++j) {
      if (delays(i, j) <= max_age_steps) {
        emax = std::max(emax, delays(i, j) - l.command_delay[static_cast<size_t>(i)]);
      }
    }
  }
  if (2 * n * emax + bsum < 2 * n * dmax) {
    l.output_depth = emax;
    l.extra_states = 2 * n * emax + bsum;
  } else {
    std::fill(l.command_delay.begin(), l.command_delay.end(), 0);
    l.output_depth = dmax;
    l.extra_states = 2 * n * dmax;
  }
  return l;
}

Eigen::MatrixXd DelayedLoopMatrix(const DiscretePlant& plant, const Eigen::MatrixXd& c1,
                                  const Eigen::MatrixXd& c2, const Eigen::MatrixXi& delays,
                                  int max_age_steps) {
  return DelayedLoopMatrix(plant.ad(), plant.bd(), plant.continuous().c_rate,
                           plant.continuous().c_disp, c1, c2, delays, max_age_steps);
}

Eigen::MatrixXd DelayedLoopMatrix(const Eigen::MatrixXd& ad, const Eigen::MatrixXd& bd,
                                  const Eigen::MatrixXd& c_rate, const Eigen::MatrixXd& c_disp,
                                  const Eigen::MatrixXd& c1, const Eigen::MatrixXd& c2,
                                  const Eigen::MatrixXi& delays, int max_age_steps) {
  const Eigen::Index dim = ad.rows();
  const Eigen::Index n = bd.cols();
  const DelayLayout layout = LayoutOfDelays(delays, max_age_steps);
  const std::vector<int>& b = layout.command_delay;
  const int depth = layout.output_depth;
  const Eigen::Index zdim = static_cast<Eigen::Index>(depth) * 2 * n;
  std::vector<Eigen::Index> u_slot(static_cast<size_t>(n));  // first slot of pair i's commands
  Eigen::Index big = dim + zdim;
  for (Eigen::Index i = 0; i < n; ++i) {
    u_slot[static_cast<size_t>(i)] = big;
    big += b[static_cast<size_t>(i)];
  }
  Eigen::MatrixXd f = Eigen::MatrixXd::Zero(big, big);
  f.topLeftCorner(dim, dim) = ad;
  // v_i(k) = -sum_j [C1(i,j) z1_j(k-e) + C2(i,j) z2_j(k-e)]: from x_k (e = 0) or a history slot.
  Eigen::MatrixXd law = Eigen::MatrixXd::Zero(n, big);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < n; ++j) {
      const int d = delays(i, j);
      if (d > max_age_steps) continue;
      const int e = d - b[static_cast<size_t>(i)];
      if (e == 0) {
        law.block(i, 0, 1, dim) -= c1(i, j) * c_rate.row(j) + c2(i, j) * c_disp.row(j);
      } else {
        const Eigen::Index slot = dim + (e - 1) * 2 * n;  // z_{k-e}
        law(i, slot + j) -= c1(i, j);
        law(i, slot + n + j) -= c2(i, j);
      }
    }
  }
  // The applied command: v_i(k) now, or v_i(k - b_i) from the last slot of pair i's line.
  for (Eigen::Index i = 0; i < n; ++i) {
    const int bi = b[static_cast<size_t>(i)];
    if (bi == 0) {
      f.topRows(dim) += bd.col(i) * law.row(i);
    } else {
      const Eigen::Index slot = u_slot[static_cast<size_t>(i)];
      f.block(0, slot + bi - 1, dim, 1) += bd.col(i);
      f.row(slot) = law.row(i);  // v_i(k) enters the line ...
      for (int l = 1; l < bi; ++l) f(slot + l, slot + l - 1) = 1.0;  // ... and moves along
    }
  }
  if (depth > 0) {
    // z_k enters the first slot; older ones shift down.
    f.block(dim, 0, n, dim) = c_rate;
    f.block(dim + n, 0, n, dim) = c_disp;
    for (int l = 1; l < depth; ++l) {
      f.block(dim + l * 2 * n, dim + (l - 1) * 2 * n, 2 * n, 2 * n).setIdentity();
    }
  }
  return f;
}

}  // namespace dofc::sim
