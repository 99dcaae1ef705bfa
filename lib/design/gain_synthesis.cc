#include "design/gain_synthesis.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <Eigen/LU>
#include <Eigen/SVD>
#include <cmath>

#include "model/input_error.hpp"

namespace dofc::design {

Eigen::MatrixXd StationRows(const modal::ModalBasis& basis, const std::vector<int>& stations) {
  Eigen::MatrixXd theta(static_cast<Eigen::Index>(stations.size()), basis.count());
  for (size_t i = 0; i < stations.size(); ++i) {
    theta.row(static_cast<Eigen::Index>(i)) = basis.phi.row(stations[i] - 1);
  }
  return theta;
}

ThetaConditioning ConditionOf(const Eigen::MatrixXd& theta_i) {
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(theta_i);
  const auto& s = svd.singularValues();
  return ThetaConditioning{s(s.size() - 1), s(0)};
}

namespace {

// Explains why Theta_I is (nearly) singular: which mode, or which modes, the stations miss.
std::string WhatIsNotSeen(const Eigen::MatrixXd& theta_i, const std::vector<int>& stations) {
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(theta_i, Eigen::ComputeFullV);
  const Eigen::VectorXd v = svd.matrixV().col(theta_i.cols() - 1).cwiseAbs();
  Eigen::Index first = 0;
  v.maxCoeff(&first);
  const double column_norm = theta_i.col(first).norm();
  const double scale = theta_i.norm();
  if (column_norm <= 1e-6 * scale || v(first) > 0.99) {
    return fmt::format("stations {{{}}} cannot see mode {} (|Phi| <= {:.3g} at those stations)",
                       fmt::join(stations, ","), first + 1, theta_i.col(first).cwiseAbs().maxCoeff());
  }
  Eigen::VectorXd rest = v;
  rest(first) = 0.0;
  Eigen::Index second = 0;
  rest.maxCoeff(&second);
  return fmt::format("stations {{{}}} cannot tell mode {} from mode {} (their shapes are proportional "
                     "at those stations)",
                     fmt::join(stations, ","), std::min(first, second) + 1,
                     std::max(first, second) + 1);
}

Eigen::MatrixXd Congruence(const Eigen::PartialPivLU<Eigen::MatrixXd>& lu,
                           const Eigen::VectorXd& diag) {
  // C = Theta^{-T} diag Theta^{-1}; with X = Theta^{-1}, C = X^T diag X.
  const Eigen::Index n = diag.size();
  const Eigen::MatrixXd x = lu.solve(Eigen::MatrixXd::Identity(n, n));
  Eigen::MatrixXd c = x.transpose() * diag.asDiagonal() * x;
  return 0.5 * (c + c.transpose());
}

}  // namespace

Gains SynthesizeGains(const modal::ModalBasis& basis, const std::vector<int>& stations,
                      const Eigen::VectorXd& rate_diag, const Eigen::VectorXd& displacement_diag,
                      double max_condition) {
  const auto n = static_cast<Eigen::Index>(stations.size());
  const Eigen::MatrixXd theta_i = StationRows(basis, stations).leftCols(n);
  Gains g;
  g.theta = ConditionOf(theta_i);
  if (!(g.theta.condition() <= max_condition)) {
    throw model::InputError(fmt::format(
        "Design: Theta_I = S Phi_I is {} (condition number {:.3g}, limit {:.3g}): {}; choose other "
        "stations, or let the location criterion place the pairs (pairs {{ place: {} }} or "
        "--place {} --criterion conditioning){}",
        g.theta.sigma_min <= 1e-12 * g.theta.sigma_max ? "singular" : "ill-conditioned",
        g.theta.condition(), max_condition, WhatIsNotSeen(theta_i, stations), n, n,
        g.theta.sigma_min <= 1e-12 * g.theta.sigma_max
            ? ""
            : "; to accept it anyway raise the limit (--max-condition C, or design { "
              "max_condition: C })"));
  }
  const Eigen::PartialPivLU<Eigen::MatrixXd> lu(theta_i);
  g.rate_diag = rate_diag;
  g.rate = Congruence(lu, rate_diag);
  g.displacement_diag = displacement_diag;
  g.displacement = displacement_diag.size() == n ? Congruence(lu, displacement_diag)
                                                 : Eigen::MatrixXd::Zero(n, n);
  return g;
}

}  // namespace dofc::design
