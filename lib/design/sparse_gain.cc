#include "design/sparse_gain.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

namespace dofc::design {
namespace {

Eigen::MatrixXd ProjectPsd(const Eigen::MatrixXd& a) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(0.5 * (a + a.transpose()));
  const Eigen::VectorXd l = eig.eigenvalues().cwiseMax(0.0);
  return eig.eigenvectors() * l.asDiagonal() * eig.eigenvectors().transpose();
}

double Objective(const Eigen::MatrixXd& wt, const Eigen::MatrixXd& c) {
  // W Theta^T C Theta W - I (the target is the identity in these coordinates).
  const Eigen::MatrixXd e = wt * c * wt.transpose();
  return (e - Eigen::MatrixXd::Identity(e.rows(), e.cols())).norm();
}

}  // namespace

SparseGain SynthesizeSparseGain(const Eigen::MatrixXd& theta_i, const Eigen::VectorXd& target,
                                const CommunicationGraph& graph, const SparseGainOptions& o) {
  const Eigen::Index n = theta_i.rows();
  SparseGain out;
  // wt = W Theta^T: the targeted block in relative units, Theta^T C Theta -> wt C wt^T.
  const Eigen::MatrixXd wt = target.cwiseSqrt().cwiseInverse().asDiagonal() * theta_i.transpose();
  const Eigen::PartialPivLU<Eigen::MatrixXd> lu(theta_i);
  const Eigen::MatrixXd inv = lu.inverse();
  const Eigen::MatrixXd full = inv.transpose() * target.asDiagonal() * inv;
  {
    Eigen::MatrixXd masked = full;
    for (Eigen::Index i = 0; i < n; ++i) {
      for (Eigen::Index j = 0; j < n; ++j) {
        if (!graph.Allowed(static_cast<int>(i), static_cast<int>(j))) masked(i, j) = 0.0;
      }
    }
    out.objective_projected = Objective(wt, ProjectPsd(masked));
  }
  if (graph.full()) {
    out.c = 0.5 * (full + full.transpose());
    out.objective = Objective(wt, out.c);
    out.converged = true;
    return out;
  }
  // Free entries: the diagonal and the upper entry of every edge.
  std::vector<std::pair<Eigen::Index, Eigen::Index>> free;
  for (Eigen::Index i = 0; i < n; ++i) free.push_back({i, i});
  for (const auto& [i, j] : graph.edges) free.push_back({i, j});
  const auto m = static_cast<Eigen::Index>(free.size());
  // The linear map c -> vec(wt C(c) wt^T), column k from the k-th basis matrix.
  Eigen::MatrixXd map(n * n, m);
  Eigen::VectorXd weight(m);  // ||C||_F^2 = sum_k weight_k c_k^2
  for (Eigen::Index k = 0; k < m; ++k) {
    const auto [i, j] = free[static_cast<size_t>(k)];
    Eigen::MatrixXd e = wt.col(i) * wt.col(j).transpose();
    if (i != j) e += e.transpose().eval();
    map.col(k) = Eigen::Map<const Eigen::VectorXd>(e.data(), n * n);
    weight(k) = i == j ? 1.0 : 2.0;
  }
  const Eigen::MatrixXd gram = map.transpose() * map;
  const Eigen::MatrixXd id = Eigen::MatrixXd::Identity(n, n);
  const Eigen::VectorXd rhs0 = map.transpose() * Eigen::Map<const Eigen::VectorXd>(id.data(), n * n);
  const double rho = std::max(gram.trace() / static_cast<double>(m), 1e-300);
  const Eigen::LLT<Eigen::MatrixXd> llt(2.0 * gram + rho * Eigen::MatrixXd(weight.asDiagonal()));
  auto to_matrix = [&](const Eigen::VectorXd& c) {
    Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n, n);
    for (Eigen::Index k = 0; k < m; ++k) {
      const auto [i, j] = free[static_cast<size_t>(k)];
      a(i, j) = a(j, i) = c(k);
    }
    return a;
  };
  // Start from the projected baseline.
  Eigen::MatrixXd z = ProjectPsd(full), u = Eigen::MatrixXd::Zero(n, n), c_mat;
  Eigen::VectorXd c(m), v(m);
  for (out.iterations = 1; out.iterations <= o.max_iterations; ++out.iterations) {
    const Eigen::MatrixXd target_v = z - u;
    for (Eigen::Index k = 0; k < m; ++k) {
      v(k) = target_v(free[static_cast<size_t>(k)].first, free[static_cast<size_t>(k)].second);
    }
    c = llt.solve(2.0 * rhs0 + rho * weight.cwiseProduct(v));
    c_mat = to_matrix(c);
    const Eigen::MatrixXd z_prev = z;
    z = ProjectPsd(c_mat + u);
    u += c_mat - z;
    const double primal = (c_mat - z).norm();
    const double dual = rho * (z - z_prev).norm();
    const double scale = 1.0 + std::max(c_mat.norm(), z.norm());
    if (primal <= o.tolerance * scale && dual <= o.tolerance * (1.0 + rho * u.norm())) {
      out.converged = true;
      break;
    }
  }
  // Exactly PSD on the pattern: shift by the (tiny) negative eigenvalue, if any.
  const double lmin =
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(c_mat, Eigen::EigenvaluesOnly)
          .eigenvalues()(0);
  if (lmin < 0.0) c_mat.diagonal().array() += -lmin * (1.0 + 1e-12);
  out.c = c_mat;
  out.objective = Objective(wt, out.c);
  out.iterations = std::min(out.iterations, o.max_iterations);
  return out;
}

}  // namespace dofc::design
