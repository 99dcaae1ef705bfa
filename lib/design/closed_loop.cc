#include "design/closed_loop.hpp"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <vector>

#include "modal/dense_lapack.hpp"
#include "sim/plant_state_space.hpp"

namespace dofc::design {
namespace {

int Root(std::vector<int>& parent, int i) {
  while (parent[static_cast<size_t>(i)] != i) {
    parent[static_cast<size_t>(i)] = parent[static_cast<size_t>(parent[static_cast<size_t>(i)])];
    i = parent[static_cast<size_t>(i)];
  }
  return i;
}

// Eigen's EigenSolver (the reference, and the fallback when dgeev fails). Its eigenvectors()
// builds the complex matrix from the real Schur vectors on every call: called once here.
void EigenEigen(const Eigen::MatrixXd& a, Eigen::VectorXcd& values, Eigen::MatrixXcd& vectors) {
  Eigen::EigenSolver<Eigen::MatrixXd> eig(a, /*computeEigenvectors=*/true);
  values = eig.eigenvalues();
  vectors = eig.eigenvectors();
}

// Eigenvalues and eigenvectors (columns of `vectors`) of `a`: a symmetric permutation makes it
// block diagonal with one block per connected part of its pattern (a_ij != 0 couples i and j);
// the spectrum is the union of the blocks' spectra and each eigenvector is its block's, zero
// elsewhere. Open loops with modal damping are 2 x 2 blocks, one per mode. Each block goes to
// LAPACK dgeev with right eigenvectors (Eigen if that fails). `reference`: one EigenSolver on
// the whole matrix.
Eigen::VectorXcd Eigenvalues(const Eigen::MatrixXd& a, bool reference, Eigen::MatrixXcd& vectors) {
  if (reference) {
    Eigen::VectorXcd values;
    EigenEigen(a, values, vectors);
    return values;
  }
  const auto dim = static_cast<int>(a.rows());
  std::vector<int> parent(static_cast<size_t>(dim));
  for (int i = 0; i < dim; ++i) parent[static_cast<size_t>(i)] = i;
  for (int j = 0; j < dim; ++j) {
    for (int i = 0; i < dim; ++i) {
      if (i != j && a(i, j) != 0.0) {
        const int ri = Root(parent, i);
        const int rj = Root(parent, j);
        if (ri != rj) parent[static_cast<size_t>(std::max(ri, rj))] = std::min(ri, rj);
      }
    }
  }
  std::vector<std::vector<int>> blocks;
  std::vector<int> block_of(static_cast<size_t>(dim), -1);
  for (int i = 0; i < dim; ++i) {
    const int r = Root(parent, i);
    if (block_of[static_cast<size_t>(r)] < 0) {
      block_of[static_cast<size_t>(r)] = static_cast<int>(blocks.size());
      blocks.emplace_back();
    }
    blocks[static_cast<size_t>(block_of[static_cast<size_t>(r)])].push_back(i);
  }
  Eigen::VectorXcd out(dim);
  vectors = Eigen::MatrixXcd::Zero(dim, dim);
  Eigen::Index at = 0;
  for (const std::vector<int>& b : blocks) {
    const auto m = static_cast<Eigen::Index>(b.size());
    if (m == 1) {
      vectors(b[0], at) = 1.0;
      out(at++) = a(b[0], b[0]);
      continue;
    }
    Eigen::MatrixXd sub(m, m);
    for (Eigen::Index q = 0; q < m; ++q) {
      for (Eigen::Index p = 0; p < m; ++p) {
        sub(p, q) = a(b[static_cast<size_t>(p)], b[static_cast<size_t>(q)]);
      }
    }
    Eigen::VectorXcd values;
    Eigen::MatrixXcd block_vectors;
    const Eigen::MatrixXd keep = sub;
    if (!modal::NonsymmetricEigen(sub, values, &block_vectors) || !values.allFinite() ||
        !block_vectors.allFinite()) {
      EigenEigen(keep, values, block_vectors);
    }
    out.segment(at, m) = values;
    for (Eigen::Index q = 0; q < m; ++q) {
      for (Eigen::Index p = 0; p < m; ++p) {
        vectors(b[static_cast<size_t>(p)], at + q) = block_vectors(p, q);
      }
    }
    at += m;
  }
  return out;
}

}  // namespace

Eigen::MatrixXd ModalDamping(const model::Structure& s, const modal::ModalBasis& basis) {
  return sim::ModalDampingMatrix(s, basis);
}

ClosedLoop AnalyseClosedLoop(const model::Structure& structure, const modal::ModalBasis& basis,
                             const std::vector<int>& stations, const Gains& gains,
                             const ClosedLoopOptions& options) {
  const auto n = static_cast<Eigen::Index>(stations.size());
  Eigen::Index r = basis.count();
  const bool full = basis.complete && structure.dof() <= options.full_limit;
  if (!full) r = std::min<Eigen::Index>(r, basis.complete ? options.full_limit : r);
  const bool lag = options.sensor_lag_beta_per_s > 0.0;
  const bool act = options.actuator.enabled();
  const bool compensated = act && options.actuator.compensated;

  sim::PlantOptions po;
  po.pair_mass_kg = options.pair_mass_kg;
  po.sensor_lag_beta_per_s = options.sensor_lag_beta_per_s;
  if (act && !compensated) {
    po.actuator_beta1_per_s = options.actuator.beta1_per_s;
    po.actuator_beta2_per_s2 = options.actuator.beta2_per_s2;
  }
  const sim::PlantStateSpace plant = sim::BuildPlant(structure, basis, stations, po, r);
  // u_cmd = -C1 z1 - C2 z2 as a function of the plant state.
  const Eigen::MatrixXd law = -(gains.rate * plant.c_rate + gains.displacement * plant.c_disp);
  Eigen::MatrixXd a = plant.a + plant.b * law;
  if (compensated) {
    // Eq. 2.28-2.30: epsilon = u + C1 z1 + C2 z2 obeys eps'' + beta1 eps' + beta2 eps = 0 and
    // adds to the ideal force: a block-triangular system, ideal poles plus the actuator's own.
    const Eigen::Index dim = plant.dim();
    Eigen::MatrixXd full_a = Eigen::MatrixXd::Zero(dim + 2 * n, dim + 2 * n);
    full_a.topLeftCorner(dim, dim) = a;
    full_a.block(0, dim, dim, n) = plant.b;  // epsilon enters like a force command
    full_a.block(dim, dim + n, n, n).setIdentity();
    full_a.block(dim + n, dim, n, n) =
        -options.actuator.beta2_per_s2 * Eigen::MatrixXd::Identity(n, n);
    full_a.block(dim + n, dim + n, n, n) =
        -options.actuator.beta1_per_s * Eigen::MatrixXd::Identity(n, n);
    a = full_a;
  }
  const Eigen::Index dim = a.rows();

  Eigen::MatrixXcd eigenvectors;
  const Eigen::VectorXcd eigenvalues = Eigenvalues(a, options.reference_solver, eigenvectors);
  ClosedLoop out;
  out.modes_used = r;
  out.states = dim;
  out.reduced = r < structure.dof();
  out.max_real_part = -INFINITY;
  std::vector<Eigen::Index> column;  // eigenvector column of each listed pole
  for (Eigen::Index i = 0; i < dim; ++i) {
    const std::complex<double> l = eigenvalues(i);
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
    column.push_back(i);
  }
  {
    std::vector<size_t> order(out.poles.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](size_t x, size_t y) {
      return out.poles[x].frequency_rad_s < out.poles[y].frequency_rad_s;
    });
    std::vector<ClosedLoopPole> poles;
    std::vector<Eigen::Index> cols;
    for (size_t i : order) {
      poles.push_back(out.poles[i]);
      cols.push_back(column[i]);
    }
    out.poles = std::move(poles);
    column = std::move(cols);
  }
  // One pole per structural mode: the share of each mode in each pole's eigenvector energy,
  // e_i = (omega_i^2 + |lambda|^2) |v_i|^2 (q' = lambda q), then the largest shares first.
  const Eigen::Index poles_n = static_cast<Eigen::Index>(out.poles.size());
  Eigen::MatrixXd share = Eigen::MatrixXd::Zero(poles_n, r);
  for (Eigen::Index k = 0; k < poles_n; ++k) {
    const Eigen::VectorXcd v = eigenvectors.col(column[static_cast<size_t>(k)]);
    const double l2 = std::norm(out.poles[static_cast<size_t>(k)].lambda);
    double total = 0.0, plain = 0.0;
    for (Eigen::Index i = 0; i < r; ++i) {
      const double w = basis.omega_rad_s(i);
      share(k, i) = (w * w + l2) * std::norm(v(i));
      total += share(k, i);
      plain += std::norm(v(i));
    }
    if (total > 0.0) {
      share.row(k) /= total;
    } else if (plain > 0.0) {  // a rigid mode's pole at 0: the displacements alone
      for (Eigen::Index i = 0; i < r; ++i) share(k, i) = std::norm(v(i)) / plain;
    }
  }
  std::vector<std::pair<Eigen::Index, Eigen::Index>> pairs;
  pairs.reserve(static_cast<size_t>(poles_n * r));
  for (Eigen::Index k = 0; k < poles_n; ++k) {
    for (Eigen::Index i = 0; i < r; ++i) pairs.push_back({k, i});
  }
  std::stable_sort(pairs.begin(), pairs.end(), [&](const auto& x, const auto& y) {
    return share(x.first, x.second) > share(y.first, y.second);
  });
  std::vector<Eigen::Index> of_mode(static_cast<size_t>(r), -1);
  Eigen::Index assigned = 0;
  for (const auto& [k, i] : pairs) {
    if (assigned == r) break;
    auto& pole = out.poles[static_cast<size_t>(k)];
    if (pole.mode != 0 || of_mode[static_cast<size_t>(i)] >= 0) continue;
    pole.mode = static_cast<int>(i) + 1;
    of_mode[static_cast<size_t>(i)] = k;
    ++assigned;
  }
  for (Eigen::Index i = 0; i < r; ++i) {
    const Eigen::Index k = of_mode[static_cast<size_t>(i)];
    if (k >= 0) out.modes.push_back(out.poles[static_cast<size_t>(k)]);
  }
  std::string extras;
  if (options.pair_mass_kg > 0.0)
    extras += fmt::format(", pair mass {:g} kg", options.pair_mass_kg);
  if (lag) extras += fmt::format(", rate-sensor lag beta {:g} 1/s", options.sensor_lag_beta_per_s);
  if (act) {
    extras += fmt::format(", actuator beta1 {:g} beta2 {:g}{}", options.actuator.beta1_per_s,
                          options.actuator.beta2_per_s2,
                          options.actuator.compensated ? " (compensated, eq. 2.28)" : "");
  }
  out.model = out.reduced ? fmt::format("reduced model: lowest {} of {} modes{}", r,
                                        structure.dof(), extras)
                          : fmt::format("full model: all {} modes{}", r, extras);
  return out;
}

}  // namespace dofc::design
