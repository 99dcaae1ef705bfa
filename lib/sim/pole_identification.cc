#include "sim/pole_identification.hpp"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>

namespace dofc::sim {

std::vector<Pole> DiscreteToContinuousPoles(const Eigen::MatrixXd& f, double period_s) {
  Eigen::EigenSolver<Eigen::MatrixXd> eig(f, /*computeEigenvectors=*/false);
  return DiscreteToContinuousPoles(Eigen::VectorXcd(eig.eigenvalues()), period_s);
}

std::vector<Pole> DiscreteToContinuousPoles(const Eigen::VectorXcd& eigenvalues, double period_s) {
  std::vector<Pole> out;
  for (Eigen::Index i = 0; i < eigenvalues.size(); ++i) {
    const std::complex<double> z = eigenvalues(i);
    if (z.imag() < 0.0) continue;
    if (std::abs(z) == 0.0) continue;  // a pure delay state: no continuous counterpart
    const std::complex<double> s = std::log(z) / period_s;
    Pole p;
    p.s = s;
    p.frequency_rad_s = std::abs(s);
    p.damping_ratio = p.frequency_rad_s > 0.0 ? -s.real() / p.frequency_rad_s : 0.0;
    out.push_back(p);
  }
  std::sort(out.begin(), out.end(),
            [](const Pole& a, const Pole& b) { return a.frequency_rad_s < b.frequency_rad_s; });
  return out;
}

std::vector<Pole> IdentifyPoles(const Eigen::MatrixXd& states, double period_s, double floor) {
  const double first = states.col(0).norm();
  Eigen::Index k = states.cols();
  while (k > states.rows() + 1 && states.col(k - 1).norm() < floor * first) --k;
  const Eigen::MatrixXd x0 = states.leftCols(k - 1);
  const Eigen::MatrixXd x1 = states.middleCols(1, k - 1);
  // F = X1 X0^+ solved as X0^T F^T = X1^T.
  const Eigen::MatrixXd ft = x0.transpose().colPivHouseholderQr().solve(x1.transpose());
  return DiscreteToContinuousPoles(Eigen::MatrixXd(ft.transpose()), period_s);
}

std::vector<Pole> IdentifyPolesWithLags(const Eigen::MatrixXd& states, double period_s,
                                        const std::vector<int>& lags, double floor) {
  if (lags.empty() || (lags.size() == 1 && lags[0] == 0)) {
    return IdentifyPoles(states, period_s, floor);
  }
  const Eigen::Index r = states.rows();
  const int lmax = *std::max_element(lags.begin(), lags.end());
  const auto m = static_cast<Eigen::Index>(lags.size());
  const double first = states.col(0).norm();
  Eigen::Index k = states.cols();
  while (k > lmax + m * r + 1 && states.col(k - 1).norm() < floor * first) --k;
  // Rows: samples k' = lmax .. k-2; regressors [x_{k'-l} for l in lags]; target x_{k'+1}.
  const Eigen::Index rows = k - 1 - lmax;
  Eigen::MatrixXd a(rows, m * r), b(rows, r);
  for (Eigen::Index t = 0; t < rows; ++t) {
    const Eigen::Index kk = t + lmax;
    for (Eigen::Index l = 0; l < m; ++l) {
      a.block(t, l * r, 1, r) = states.col(kk - lags[static_cast<size_t>(l)]).transpose();
    }
    b.row(t) = states.col(kk + 1).transpose();
  }
  const Eigen::MatrixXd coef = a.colPivHouseholderQr().solve(b);  // (m r) x r
  // Companion form on [x_k, x_{k-1}, ..., x_{k-lmax}].
  const Eigen::Index big = r * (lmax + 1);
  Eigen::MatrixXd f = Eigen::MatrixXd::Zero(big, big);
  for (Eigen::Index l = 0; l < m; ++l) {
    f.block(0, lags[static_cast<size_t>(l)] * r, r, r) += coef.middleRows(l * r, r).transpose();
  }
  for (int l = 1; l <= lmax; ++l) f.block(l * r, (l - 1) * r, r, r).setIdentity();
  return DiscreteToContinuousPoles(f, period_s);
}

double EnvelopeDampingRatio(const Eigen::MatrixXd& states, Eigen::Index mode,
                            double omega_rad_s, double period_s) {
  const Eigen::Index r = states.rows() / 2;
  const Eigen::Index k = states.cols();
  Eigen::VectorXd e(k);
  for (Eigen::Index j = 0; j < k; ++j) {
    const double x = states(mode, j), v = states(r + mode, j);
    e(j) = 0.5 * (v * v + omega_rad_s * omega_rad_s * x * x);
  }
  const double floor = 1e-12 * e.maxCoeff();
  double n = 0, st = 0, sy = 0, stt = 0, sty = 0;
  for (Eigen::Index j = 0; j < k; ++j) {
    if (!(e(j) > floor)) continue;
    const double t = static_cast<double>(j) * period_s, y = std::log(e(j));
    n += 1;
    st += t;
    sy += y;
    stt += t * t;
    sty += t * y;
  }
  if (n < 3) return std::numeric_limits<double>::quiet_NaN();
  const double slope = (n * sty - st * sy) / (n * stt - st * st);
  return -slope / (2.0 * omega_rad_s);
}

ModalFit FitModePole(const Eigen::MatrixXd& states, Eigen::Index mode, double omega_rad_s,
                     double period_s) {
  ModalFit out;
  const Eigen::Index r = states.rows() / 2;
  const Eigen::Index k = states.cols();
  auto at = [&](Eigen::Index j) {
    return Eigen::Vector2d(omega_rad_s * states(mode, j), states(r + mode, j));
  };
  double peak = 0.0;
  for (Eigen::Index j = 0; j < k; ++j) {
    const double e = at(j).squaredNorm();
    if (std::isfinite(e)) peak = std::max(peak, e);
  }
  // Pairs (k, k+1) while the state is above 1e-9 of its peak amplitude; non-finite ones never.
  Eigen::Index used = 0;
  Eigen::Matrix2d xx = Eigen::Matrix2d::Zero(), yx = Eigen::Matrix2d::Zero();
  double yy = 0.0;
  for (Eigen::Index j = 0; j + 1 < k; ++j) {
    const Eigen::Vector2d x = at(j), y = at(j + 1);
    if (!x.allFinite() || !y.allFinite() || !(x.squaredNorm() > 1e-18 * peak)) continue;
    xx += x * x.transpose();
    yx += y * x.transpose();
    yy += y.squaredNorm();
    ++used;
  }
  out.samples = used;
  if (used < 8) {
    out.note =
        fmt::format("{} samples of mode {} above 1e-9 of its peak; 8 needed", used, mode + 1);
    return out;
  }
  const Eigen::Matrix2d f = yx * xx.inverse();
  // ||Y - F X||^2 = tr(YY') - 2 tr(F XY') + tr(F XX' F') from the accumulated moments.
  const double err2 = yy - 2.0 * (f * yx.transpose()).trace() + (f * xx * f.transpose()).trace();
  out.residual = yy > 0.0 ? std::sqrt(std::max(err2, 0.0) / yy) : 0.0;
  const double tr = f.trace(), det = f.determinant();
  const double disc = tr * tr / 4.0 - det;
  if (!(disc < 0.0) || !std::isfinite(disc)) {
    out.note = fmt::format(
        "the one-step map of mode {} has no oscillatory pole (real "
        "eigenvalues)",
        mode + 1);
    return out;
  }
  const std::complex<double> z(tr / 2.0, std::sqrt(-disc));
  const std::complex<double> s = std::log(z) / period_s;
  out.pole.s = s;
  out.pole.frequency_rad_s = std::abs(s);
  out.pole.damping_ratio =
      out.pole.frequency_rad_s > 0.0 ? -s.real() / out.pole.frequency_rad_s : 0.0;
  out.ok = true;
  return out;
}

Pole NearestPole(const std::vector<Pole>& candidates, const Pole& target) {
  Pole best;
  double dist = std::numeric_limits<double>::infinity();
  const double scale = std::max(std::abs(target.s), 1e-300);
  for (const auto& c : candidates) {
    const double d = std::abs(c.s - target.s) / scale;
    if (d < dist) {
      dist = d;
      best = c;
    }
  }
  return best;
}

}  // namespace dofc::sim
