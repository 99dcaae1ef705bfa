#include "design/closed_loop.hpp"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <vector>

#include "design/low_rank_eigenvalues.hpp"
#include "design/low_rank_eigenvectors.hpp"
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

// Connected parts of the pattern of `a` (a_ij != 0 couples i and j), each in increasing order.
std::vector<std::vector<int>> Blocks(const Eigen::MatrixXd& a) {
  const auto dim = static_cast<int>(a.rows());
  std::vector<int> parent(static_cast<size_t>(dim));
  for (int i = 0; i < dim; ++i) parent[static_cast<size_t>(i)] = i;
  for (int j = 0; j < dim; ++j) {
    int rj = Root(parent, j);
    const double* column = a.col(j).data();
    for (int i = 0; i < dim; ++i) {
      if (column[i] == 0.0 || i == j || parent[static_cast<size_t>(i)] == rj) continue;
      const int ri = Root(parent, i);
      if (ri != rj) {
        parent[static_cast<size_t>(std::max(ri, rj))] = std::min(ri, rj);
        rj = std::min(ri, rj);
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
  return blocks;
}

// A pole the analysis lists: real, or the member of a conjugate pair with Im > 0.
bool Listed(std::complex<double> l) {
  const bool is_real = std::abs(l.imag()) <= 1e-12 * std::max(1.0, std::abs(l));
  return is_real || l.imag() > 0.0;
}

// a = a0 + u vt with a0 the open loop (small blocks) and u vt the feedback (rank n).
struct LowRankSplit {
  const Eigen::MatrixXd& a0;
  const Eigen::MatrixXd& u;
  const Eigen::MatrixXd& vt;
};

// One block's spectrum: its eigenvalues and the vectors of its listed ones (columns of
// `vectors`; `column_of[q]` is the column of value q, -1 exactly when it is not listed).
struct BlockSpectrum {
  Eigen::VectorXcd values;
  Eigen::MatrixXcd vectors;
  std::vector<Eigen::Index> column_of;
  bool low_rank = false;         // vectors by LowRankEigenvectors
  bool low_rank_values = false;  // values by LowRankEigenvalues (and their vectors checked)
};

// By dgeev's eigenvalues and LowRankEigenvectors when the block is large against the feedback's
// rank; otherwise, or when that gives up, dgeev with right eigenvectors (Eigen if that fails).
BlockSpectrum BlockEigen(const Eigen::MatrixXd& sub, const std::vector<int>& b,
                         const LowRankSplit* split) {
  const auto m = static_cast<Eigen::Index>(b.size());
  BlockSpectrum out;
  auto list = [&] {
    std::vector<Eigen::Index> wanted;
    out.column_of.assign(static_cast<size_t>(m), -1);
    for (Eigen::Index q = 0; q < m; ++q) {
      if (Listed(out.values(q))) {
        out.column_of[static_cast<size_t>(q)] = static_cast<Eigen::Index>(wanted.size());
        wanted.push_back(q);
      }
    }
    return wanted;
  };
  if (split != nullptr && m >= 16 && m >= 4 * split->u.cols()) {
    Eigen::MatrixXd a0(m, m), vt(split->vt.rows(), m), u(m, split->u.cols());
    for (Eigen::Index q = 0; q < m; ++q) {
      const int bq = b[static_cast<size_t>(q)];
      for (Eigen::Index p = 0; p < m; ++p) a0(p, q) = split->a0(b[static_cast<size_t>(p)], bq);
      vt.col(q) = split->vt.col(bq);
      u.row(q) = split->u.row(bq);
    }
    const std::vector<std::vector<int>> a0_blocks = Blocks(a0);
    const double norm = sub.norm();
    // The eigenvalues by a single-precision solve refined by LowRankEigenvalues where that pays,
    // else (or when it gives up) by dgeev; the vectors by inverse iteration, which checks every
    // value's residual.
    bool found = LowRankEigenvaluesPay(m, u.cols()) &&
                 modal::NonsymmetricEigenvaluesSingle(sub, out.values) &&
                 LowRankEigenvalues(a0, a0_blocks, u, vt, norm, out.values);
    out.low_rank_values = found;
    if (!found) {
      Eigen::MatrixXd work = sub;
      found = modal::NonsymmetricEigen(work, out.values, nullptr) && out.values.allFinite();
    }
    if (found) {
      const std::vector<Eigen::Index> wanted = list();
      if (out.low_rank_values) {
        // All vectors from one batch; one by one for those it misses.
        const std::vector<size_t> missed =
            BatchedLowRankEigenvectors(a0, a0_blocks, u, vt, out.values, wanted, norm, out.vectors);
        std::vector<Eigen::Index> rest;
        for (size_t k : missed) rest.push_back(wanted[k]);

        Eigen::MatrixXcd rest_vectors;
        if (rest.empty() ||
            LowRankEigenvectors(a0, a0_blocks, u, vt, out.values, rest, norm, rest_vectors)) {
          for (size_t k = 0; k < missed.size(); ++k) {
            out.vectors.col(static_cast<Eigen::Index>(missed[k])) =
                rest_vectors.col(static_cast<Eigen::Index>(k));
          }
          out.low_rank = true;
          return out;
        }
      } else if (LowRankEigenvectors(a0, a0_blocks, u, vt, out.values, wanted, norm, out.vectors)) {
        out.low_rank = true;
        return out;
      }
    }
    out.low_rank_values = false;
  }
  Eigen::MatrixXd work = sub;
  Eigen::MatrixXcd all;
  if (!modal::NonsymmetricEigen(work, out.values, &all) || !out.values.allFinite() ||
      !all.allFinite()) {
    EigenEigen(sub, out.values, all);
  }
  const std::vector<Eigen::Index> wanted = list();
  out.vectors.resize(m, static_cast<Eigen::Index>(wanted.size()));
  for (size_t k = 0; k < wanted.size(); ++k) {
    out.vectors.col(static_cast<Eigen::Index>(k)) = all.col(wanted[k]);
  }
  return out;
}

// The spectrum of `a` (values) and, for each listed value i, the first `rows` entries of its
// eigenvector in shapes.col(slot[i]) (slot[i] = -1 for the others). A symmetric permutation
// makes `a` block diagonal with one block per connected part of its pattern; the spectrum is
// the union of the blocks' spectra and each eigenvector is its block's, zero elsewhere. Open
// loops with modal damping are 2 x 2 blocks, one per mode. `reference`: one EigenSolver on the
// whole matrix. `low_rank_blocks` counts the blocks whose vectors came from
// LowRankEigenvectors, `low_rank_value_blocks` those whose values came from LowRankEigenvalues.
Eigen::VectorXcd Eigenvalues(const Eigen::MatrixXd& a, bool reference, const LowRankSplit* split,
                             Eigen::Index rows, Eigen::MatrixXcd& shapes,
                             std::vector<Eigen::Index>& slot, int& low_rank_blocks,
                             int& low_rank_value_blocks) {
  const auto dim = static_cast<int>(a.rows());
  std::vector<std::vector<int>> blocks;
  std::vector<BlockSpectrum> spectra;
  if (reference) {
    blocks.emplace_back(static_cast<size_t>(dim));
    for (int i = 0; i < dim; ++i) blocks[0][static_cast<size_t>(i)] = i;
    BlockSpectrum whole;
    EigenEigen(a, whole.values, whole.vectors);
    whole.column_of.resize(static_cast<size_t>(dim));
    for (int i = 0; i < dim; ++i) {
      whole.column_of[static_cast<size_t>(i)] = Listed(whole.values(i)) ? i : -1;
    }
    spectra.push_back(std::move(whole));
  } else {
    blocks = Blocks(a);
    for (const std::vector<int>& b : blocks) {
      const auto m = static_cast<Eigen::Index>(b.size());
      BlockSpectrum bs;
      if (m == 1) {
        bs.values = Eigen::VectorXcd::Constant(1, a(b[0], b[0]));
        bs.vectors = Eigen::MatrixXcd::Ones(1, 1);
        bs.column_of = {0};
      } else {
        Eigen::MatrixXd sub(m, m);
        for (Eigen::Index q = 0; q < m; ++q) {
          for (Eigen::Index p = 0; p < m; ++p) {
            sub(p, q) = a(b[static_cast<size_t>(p)], b[static_cast<size_t>(q)]);
          }
        }
        bs = BlockEigen(sub, b, split);
        if (bs.low_rank) ++low_rank_blocks;
        if (bs.low_rank_values) ++low_rank_value_blocks;
      }
      spectra.push_back(std::move(bs));
    }
  }
  Eigen::VectorXcd out(dim);
  slot.assign(static_cast<size_t>(dim), -1);
  Eigen::Index listed = 0;
  for (const BlockSpectrum& bs : spectra) {
    for (Eigen::Index c : bs.column_of) listed += c >= 0 ? 1 : 0;
  }
  shapes = Eigen::MatrixXcd::Zero(rows, listed);
  Eigen::Index at = 0, next = 0;
  for (size_t k = 0; k < spectra.size(); ++k) {
    const BlockSpectrum& bs = spectra[k];
    const std::vector<int>& b = blocks[k];
    for (Eigen::Index q = 0; q < bs.values.size(); ++q, ++at) {
      out(at) = bs.values(q);
      const Eigen::Index c = bs.column_of[static_cast<size_t>(q)];
      if (c < 0) continue;
      slot[static_cast<size_t>(at)] = next;
      for (size_t p = 0; p < b.size(); ++p) {
        if (b[p] < rows) shapes(b[p], next) = bs.vectors(static_cast<Eigen::Index>(p), c);
      }
      ++next;
    }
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

  ClosedLoop out;
  // The feedback's rank-n part, when the state matrix is the open loop plus B law.
  const LowRankSplit split{plant.a, plant.b, law};
  Eigen::MatrixXcd shapes;  // modal displacements (first r entries) of the listed poles
  std::vector<Eigen::Index> slot;
  const Eigen::VectorXcd eigenvalues =
      Eigenvalues(a, options.reference_solver, compensated ? nullptr : &split, r, shapes, slot,
                  out.low_rank_blocks, out.low_rank_value_blocks);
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
    if (!Listed(l)) continue;  // list each conjugate pair once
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
    const auto v = shapes.col(slot[static_cast<size_t>(column[static_cast<size_t>(k)])]);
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
  // Greedy assignment in the order of decreasing share (ties: pole, then mode, ascending). Each
  // pole offers its best mode not yet taken and the best offer is taken next, from a heap of
  // poles rather than of all poles x modes pairs (160,000 for 400 modes); a pole whose offer's
  // mode was taken meanwhile offers its next best. An offer is never worse than its pole's
  // best remaining pair, so the first offer that is still valid is the best valid pair of all:
  // the pairs are taken in the full sort's order.
  struct Candidate {
    double share;
    Eigen::Index pole, mode;
  };
  std::vector<Eigen::Index> of_mode(static_cast<size_t>(r), -1);
  const auto best_mode = [&](Eigen::Index k) {
    Eigen::Index best = -1;
    for (Eigen::Index i = 0; i < r; ++i) {
      if (of_mode[static_cast<size_t>(i)] < 0 && (best < 0 || share(k, i) > share(k, best))) {
        best = i;
      }
    }
    return best;
  };
  const auto later = [](const Candidate& x, const Candidate& y) {
    if (x.share != y.share) return x.share < y.share;
    return x.pole != y.pole ? x.pole > y.pole : x.mode > y.mode;
  };
  std::vector<Candidate> heap;
  heap.reserve(static_cast<size_t>(poles_n));
  for (Eigen::Index k = 0; k < poles_n && r > 0; ++k) {
    const Eigen::Index m = best_mode(k);
    heap.push_back({share(k, m), k, m});
  }
  std::make_heap(heap.begin(), heap.end(), later);
  Eigen::Index assigned = 0;
  while (assigned < r && !heap.empty()) {
    std::pop_heap(heap.begin(), heap.end(), later);
    const Candidate c = heap.back();
    heap.pop_back();
    if (of_mode[static_cast<size_t>(c.mode)] >= 0) {
      const Eigen::Index next = best_mode(c.pole);
      if (next >= 0) {
        heap.push_back({share(c.pole, next), c.pole, next});
        std::push_heap(heap.begin(), heap.end(), later);
      }
      continue;
    }
    out.poles[static_cast<size_t>(c.pole)].mode = static_cast<int>(c.mode) + 1;
    of_mode[static_cast<size_t>(c.mode)] = c.pole;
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
