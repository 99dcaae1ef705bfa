#include "sim/loop_identification.hpp"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>

#include "sim/delayed_loop.hpp"

namespace dofc::sim {
namespace {

// Least squares a x = b for a tall a (K x p, K >> p): a blocked Householder QR of the
// column-scaled a (linear in K), then a complete orthogonal decomposition of the p x p R (the
// rank threshold relative to each regressor's size; minimum norm where a is rank deficient).
Eigen::MatrixXd SolveScaled(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  const Eigen::Index p = a.cols();
  Eigen::VectorXd scale(p);
  for (Eigen::Index j = 0; j < p; ++j) {
    const double norm = a.col(j).norm();
    scale(j) = norm > 0.0 ? 1.0 / norm : 0.0;
  }
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(a * scale.asDiagonal());
  const Eigen::MatrixXd qtb = (qr.householderQ().transpose() * b).topRows(p);
  const Eigen::MatrixXd r = qr.matrixQR().topRows(p).triangularView<Eigen::Upper>();
  Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod;
  cod.setThreshold(1e-10);
  cod.compute(r);
  return scale.asDiagonal() * cod.solve(qtb);
}

Pole ToPole(std::complex<double> z, double period_s) {
  const std::complex<double> s = std::log(z) / period_s;
  Pole p;
  p.s = s;
  p.frequency_rad_s = std::abs(s);
  p.damping_ratio = p.frequency_rad_s > 0.0 ? -s.real() / p.frequency_rad_s : 0.0;
  return p;
}

}  // namespace

LoopIdentification IdentifyLoop(const LoopRecord& rec, const LoopStructure& st) {
  LoopIdentification out;
  const Eigen::Index r2 = rec.states.rows();
  const Eigen::Index r = r2 / 2;
  const Eigen::Index n = rec.forces.rows();
  const Eigen::Index k_all = std::min(rec.states.cols() - 1, rec.forces.cols());
  out.excited.assign(static_cast<size_t>(r), false);
  if (r == 0 || k_all <= 0) {
    out.note = "no recorded steps";
    return out;
  }
  if (!rec.states.leftCols(k_all + 1).allFinite() || !rec.forces.leftCols(k_all).allFinite()) {
    out.note = "the recorded state or forces are not finite";
    return out;
  }
  // Modal energy per mode; samples until the state decays to rounding.
  const Eigen::MatrixXd& x = rec.states;
  Eigen::VectorXd peak_mode = Eigen::VectorXd::Zero(r);
  double peak_norm = 0.0;
  for (Eigen::Index k = 0; k <= k_all; ++k) {
    peak_norm = std::max(peak_norm, x.col(k).norm());
    for (Eigen::Index i = 0; i < r; ++i) {
      peak_mode(i) = std::max(peak_mode(i), x(i, k) * x(i, k) + x(r + i, k) * x(r + i, k));
    }
  }
  if (!(peak_norm > 0.0)) {
    out.note = "the trajectory is identically zero (no initial energy, nothing to measure)";
    return out;
  }
  std::vector<Eigen::Index> modes;
  for (Eigen::Index i = 0; i < r; ++i) {
    out.excited[static_cast<size_t>(i)] = peak_mode(i) > 1e-18 * peak_mode.maxCoeff();
    if (out.excited[static_cast<size_t>(i)]) modes.push_back(i);
  }
  Eigen::Index k_end = k_all;
  while (k_end > 1 && x.col(k_end).norm() < 1e-9 * peak_norm) --k_end;
  const auto re = static_cast<Eigen::Index>(modes.size());
  const Eigen::Index dim = 2 * re;
  int dmax = 0;
  for (Eigen::Index i = 0; i < st.delays.size(); ++i) {
    if (st.delays.data()[i] <= st.max_age_steps) dmax = std::max(dmax, st.delays.data()[i]);
  }
  const Eigen::Index regressors = dim + n;
  out.samples = k_end;
  if (k_end - dmax < 4 * regressors) {
    out.note = fmt::format("too few steps: {} usable before the response decays, {} needed for "
                           "{} regressors",
                           k_end - dmax, 4 * regressors, regressors);
    return out;
  }
  if (rec.forces.leftCols(k_end).cwiseAbs().maxCoeff() == 0.0) {
    out.note = "no force was ever applied: the loop did not act";
    return out;
  }
  // The excited coordinates [q_e; q'_e].
  auto reduced = [&](Eigen::Index k, Eigen::VectorXd& v) {
    for (Eigen::Index m = 0; m < re; ++m) {
      v(m) = x(modes[static_cast<size_t>(m)], k);
      v(re + m) = x(r + modes[static_cast<size_t>(m)], k);
    }
  };
  Eigen::MatrixXd cr(n, dim), cd(n, dim);
  for (Eigen::Index m = 0; m < re; ++m) {
    const Eigen::Index i = modes[static_cast<size_t>(m)];
    cr.col(m) = st.c_rate.col(i);
    cr.col(re + m) = st.c_rate.col(r + i);
    cd.col(m) = st.c_disp.col(i);
    cd.col(re + m) = st.c_disp.col(r + i);
  }
  // (1) Plant: rows are steps k = 0 .. k_end-1.
  Eigen::MatrixXd a(k_end, regressors), b(k_end, dim);
  Eigen::VectorXd v(dim);
  // Each step's equation weighted by 1 / |[x_k; u_k]|: an exact map holds at every scale, and
  // without the weights a growing mode's late samples would drown the decayed modes' early ones
  // in rounding.
  for (Eigen::Index k = 0; k < k_end; ++k) {
    reduced(k, v);
    a.block(k, 0, 1, dim) = v.transpose();
    a.block(k, dim, 1, n) = rec.forces.col(k).transpose();
    reduced(k + 1, v);
    b.row(k) = v.transpose();
    const double w = a.row(k).norm();
    if (w > 0.0) {
      a.row(k) /= w;
      b.row(k) /= w;
    }
  }
  const Eigen::MatrixXd ab = SolveScaled(a, b).transpose();  // dim x (dim + n)
  out.plant_residual = (b - a * ab.transpose()).norm() / std::max(b.norm(), 1e-300);
  const Eigen::MatrixXd ad = ab.leftCols(dim), bd = ab.rightCols(n);
  // (2) Law: z of every step, then per pair the terms it uses.
  Eigen::MatrixXd z1(n, k_end), z2(n, k_end);
  for (Eigen::Index k = 0; k < k_end; ++k) {
    reduced(k, v);
    z1.col(k) = cr * v;
    z2.col(k) = cd * v;
  }
  out.c1 = Eigen::MatrixXd::Zero(n, n);
  out.c2 = Eigen::MatrixXd::Zero(n, n);
  double law_err = 0.0, law_norm = 0.0;
  const Eigen::Index rows = k_end - dmax;
  for (Eigen::Index i = 0; i < n; ++i) {
    std::vector<Eigen::Index> used;
    for (Eigen::Index j = 0; j < n; ++j) {
      if (st.delays(i, j) <= st.max_age_steps) used.push_back(j);
    }
    const auto nu = static_cast<Eigen::Index>(used.size());
    Eigen::MatrixXd reg(rows, 2 * nu);
    Eigen::VectorXd target(rows);
    for (Eigen::Index t = 0; t < rows; ++t) {
      const Eigen::Index k = t + dmax;
      for (Eigen::Index q = 0; q < nu; ++q) {
        const Eigen::Index j = used[static_cast<size_t>(q)];
        const Eigen::Index kk = k - st.delays(i, j);
        reg(t, q) = -z1(j, kk);
        reg(t, nu + q) = -z2(j, kk);
      }
      target(t) = rec.forces(i, k);
      const double w = reg.row(t).norm();  // as above
      if (w > 0.0) {
        reg.row(t) /= w;
        target(t) /= w;
      }
    }
    if (nu == 0) continue;
    const Eigen::VectorXd g = SolveScaled(reg, target);
    for (Eigen::Index q = 0; q < nu; ++q) {
      out.c1(i, used[static_cast<size_t>(q)]) = g(q);
      out.c2(i, used[static_cast<size_t>(q)]) = g(nu + q);
    }
    law_err += (target - reg * g).squaredNorm();
    law_norm += target.squaredNorm();
  }
  out.law_residual = law_norm > 0.0 ? std::sqrt(law_err / law_norm) : 0.0;
  // (3) The loop they make.
  out.states = dim + LayoutOfDelays(st.delays, st.max_age_steps).extra_states;
  if (!ab.allFinite() || !out.c1.allFinite() || !out.c2.allFinite()) {
    out.note = "the identified loop is not finite";
    return out;
  }
  // The poles that continue the seeds, by Newton on the plant-order characteristic matrix;
  // every pole by the eigendecomposition only when that fails.
  bool all_followed = !st.seeds.empty();
  for (const auto& z0 : st.seeds) {
    const auto z = RefineLoopPole(ad, bd, cr, cd, out.c1, out.c2, st.delays, st.max_age_steps, z0);
    out.followed.push_back(z ? std::optional<Pole>(ToPole(*z, rec.period_s)) : std::nullopt);
    all_followed = all_followed && z.has_value();
  }
  if (!all_followed) {
    const Eigen::MatrixXd f =
        DelayedLoopMatrix(ad, bd, cr, cd, out.c1, out.c2, st.delays, st.max_age_steps);
    const Eigen::VectorXcd z = Eigen::EigenSolver<Eigen::MatrixXd>(f, false).eigenvalues();
    out.poles = DiscreteToContinuousPoles(z, rec.period_s);
  }
  out.ok = true;
  return out;
}

std::optional<std::complex<double>> RefineLoopPole(
    const Eigen::MatrixXd& ad, const Eigen::MatrixXd& bd, const Eigen::MatrixXd& c_rate,
    const Eigen::MatrixXd& c_disp, const Eigen::MatrixXd& c1, const Eigen::MatrixXd& c2,
    const Eigen::MatrixXi& delays, int max_age_steps, std::complex<double> z0) {
  using C = std::complex<double>;
  const Eigen::Index dim = ad.rows(), n = bd.cols();
  if (!(std::abs(z0) > 0.0) || !std::isfinite(std::abs(z0))) return std::nullopt;
  const Eigen::MatrixXcd adc = ad.cast<C>(), bdc = bd.cast<C>();
  Eigen::MatrixXcd cz(2 * n, dim);
  cz << c_rate.cast<C>(), c_disp.cast<C>();
  C z = z0;
  Eigen::MatrixXcd k(n, 2 * n), dk(n, 2 * n);
  for (int it = 0; it < 60; ++it) {
    k.setZero();
    dk.setZero();
    for (Eigen::Index i = 0; i < n; ++i) {
      for (Eigen::Index j = 0; j < n; ++j) {
        const int d = delays(i, j);
        if (d > max_age_steps) continue;
        const C w = std::pow(z, -d), dw = -static_cast<double>(d) * std::pow(z, -d - 1);
        k(i, j) = -c1(i, j) * w;
        k(i, n + j) = -c2(i, j) * w;
        dk(i, j) = -c1(i, j) * dw;
        dk(i, n + j) = -c2(i, j) * dw;
      }
    }
    const Eigen::MatrixXcd m =
        z * Eigen::MatrixXcd::Identity(dim, dim) - adc - bdc * (k * cz);
    const Eigen::MatrixXcd dm = Eigen::MatrixXcd::Identity(dim, dim) - bdc * (dk * cz);
    const Eigen::PartialPivLU<Eigen::MatrixXcd> lu(m);
    const C tr = lu.solve(dm).trace();
    if (!std::isfinite(std::abs(tr)) || std::abs(tr) == 0.0) return std::nullopt;
    const C step = -1.0 / tr;
    z += step;
    if (!std::isfinite(std::abs(z)) || std::abs(z - z0) > 0.1 * std::abs(z0)) return std::nullopt;
    if (std::abs(step) <= 1e-14 * std::abs(z)) return z;
  }
  return std::nullopt;
}

}  // namespace dofc::sim
