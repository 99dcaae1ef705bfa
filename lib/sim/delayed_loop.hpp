#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <vector>

#include "sim/discrete_plant.hpp"

namespace dofc::sim {

/// The DOFC law when every term has its own loop delay, as the networked testbed runs it: the
/// term of station j in pair i's command uses the measurement of step k - D(i, j),
///   u_i(k) = -( sum_j C1(i,j) z1_j(k - D(i,j)) + sum_j C2(i,j) z2_j(k - D(i,j)) ),
/// with D(i, i) = sensor + command delay and D(i, j) = sensor(j) + measurement(j -> i) +
/// command(i). A term whose data does not exist yet (k < D(i, j)) or is older than
/// `max_age_steps` is left out, as the pairs do. Sums run in station order, rate terms and
/// displacement terms apart (the arithmetic of DofcCommand and of the sa nodes).
class DelayedDofcLaw {
 public:
  /// @param c1, c2 n x n gains; `delays` n x n, entries >= 0 [periods].
  /// @throws std::invalid_argument if the sizes disagree or a delay is negative.
  DelayedDofcLaw(Eigen::MatrixXd c1, Eigen::MatrixXd c2, Eigen::MatrixXi delays,
                 int max_age_steps);

  /// Records the measurements of step k (k = 0, 1, ... in order) and writes u_k into `u` (n).
  void Command(const Eigen::VectorXd& rate, const Eigen::VectorXd& displacement,
               Eigen::VectorXd& u);

 private:
  Eigen::MatrixXd c1_, c2_;
  Eigen::MatrixXi delays_;
  int max_age_;
  int depth_;
  int64_t k_ = 0;
  std::vector<Eigen::VectorXd> rate_hist_, disp_hist_;  // ring of depth_ + 1 steps
};

/// How DelayedLoopMatrix holds the delays: each pair's command delayed by command_delay[i]
/// periods and the outputs kept output_depth periods; extra_states beyond the plant's.
struct DelayLayout {
  std::vector<int> command_delay;
  int output_depth = 0;
  Eigen::Index extra_states = 0;
};
DelayLayout LayoutOfDelays(const Eigen::MatrixXi& delays, int max_age_steps);

/// The one-step matrix of the sampled loop under the per-term delays D, on the state
/// [x_k, z_{k-1}, ..., z_{k-Dmax}] with z = [z1; z2] (2n per step). Terms older than
/// max_age_steps are left out (a zero gain entry), as in DelayedDofcLaw.
/// The history is as deep as the largest delay that is used (<= max_age_steps). When it is
/// smaller, the matrix is built instead on [x_k, z history of depth max_ij (D_ij - b_i), each
/// pair's last b_i commands] with b_i = min_j D_ij (a pure command delay d: order dim + n d
/// rather than dim + 2 n d); the nonzero eigenvalues are the same.
Eigen::MatrixXd DelayedLoopMatrix(const DiscretePlant& plant, const Eigen::MatrixXd& c1,
                                  const Eigen::MatrixXd& c2, const Eigen::MatrixXi& delays,
                                  int max_age_steps);

/// As above from the one-step matrices x_{k+1} = ad x_k + bd u_k (dim x dim, dim x n) and the
/// outputs z1 = c_rate x, z2 = c_disp x (n x dim each), e.g. identified ones.
Eigen::MatrixXd DelayedLoopMatrix(const Eigen::MatrixXd& ad, const Eigen::MatrixXd& bd,
                                  const Eigen::MatrixXd& c_rate, const Eigen::MatrixXd& c_disp,
                                  const Eigen::MatrixXd& c1, const Eigen::MatrixXd& c2,
                                  const Eigen::MatrixXi& delays, int max_age_steps);

}  // namespace dofc::sim
