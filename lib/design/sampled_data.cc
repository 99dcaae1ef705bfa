#include "design/sampled_data.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>

namespace dofc::design {
namespace {

// Eigenvalues once: the poles, the spectral radius and the eigenvalue that sets it.
SampledPrediction FromLoopMatrix(const Eigen::MatrixXd& f, double period_s, int delay_steps) {
  SampledPrediction out;
  out.rate_hz = 1.0 / period_s;
  out.delay_steps = delay_steps;
  out.dim = f.rows();
  if (f.rows() == 0) return out;
  const Eigen::VectorXcd z = Eigen::EigenSolver<Eigen::MatrixXd>(f, false).eigenvalues();
  out.poles = sim::DiscreteToContinuousPoles(z, period_s);
  Eigen::Index worst = 0;
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    // Non-finite eigenvalues (a loop matrix with overflowed gains) count as unstable.
    const double m = std::isfinite(std::abs(z(i))) ? std::abs(z(i)) : INFINITY;
    if (m > out.spectral_radius || (m == out.spectral_radius && z(i).imag() > z(worst).imag())) {
      out.spectral_radius = m;
      worst = i;
    }
  }
  if (!std::isfinite(z(worst).real()) || !std::isfinite(z(worst).imag())) {
    out.spectral_radius = INFINITY;
  }
  out.worst_z = z(worst);
  return out;
}

}  // namespace

SampledPrediction PredictSampledLoop(const sim::DiscretePlant& plant, const Gains& gains,
                                     int delay_steps) {
  return FromLoopMatrix(sim::SampledLoopMatrix(plant, gains.rate, gains.displacement, delay_steps),
                        plant.period_s(), delay_steps);
}

SampledPrediction PredictSampledLoop(const sim::DiscretePlant& plant, const Gains& gains,
                                     const Eigen::MatrixXi& delays, int max_age_steps) {
  return FromLoopMatrix(
      sim::DelayedLoopMatrix(plant, gains.rate, gains.displacement, delays, max_age_steps),
      plant.period_s(), delays.size() > 0 ? delays.maxCoeff() : 0);
}

DominantMode DominantModeOf(const sim::DiscretePlant& plant, const Gains& gains,
                            const Eigen::MatrixXi& delays, int max_age_steps,
                            std::complex<double> z, const Eigen::VectorXd& omega_rad_s) {
  DominantMode out;
  if (!std::isfinite(z.real()) || !std::isfinite(z.imag())) return out;
  const Eigen::MatrixXcd f =
      sim::DelayedLoopMatrix(plant, gains.rate, gains.displacement, delays, max_age_steps)
          .cast<std::complex<double>>();
  const Eigen::Index dim = f.rows();
  // Inverse iteration with a shift just off z (exactly z would be singular).
  const std::complex<double> shift = z * (1.0 + 1e-10) + 1e-300;
  const Eigen::PartialPivLU<Eigen::MatrixXcd> lu(f - shift * Eigen::MatrixXcd::Identity(dim, dim));
  Eigen::VectorXcd v = Eigen::VectorXcd::Ones(dim);
  for (int it = 0; it < 3; ++it) {
    v = lu.solve(v);
    const double norm = v.norm();
    if (!(norm > 0.0) || !std::isfinite(norm)) return out;
    v /= norm;
  }
  const Eigen::Index r = plant.continuous().modes;
  double total = 0.0, best = -1.0;
  for (Eigen::Index i = 0; i < r && i < omega_rad_s.size(); ++i) {
    const double w = omega_rad_s(i) > 0.0 ? omega_rad_s(i) : 1.0;
    const double e = w * w * std::norm(v(i)) + std::norm(v(r + i));
    total += e;
    if (e > best) {
      best = e;
      out.mode = static_cast<int>(i) + 1;
      out.frequency_rad_s = omega_rad_s(i);
    }
  }
  out.share = total > 0.0 ? best / total : 0.0;
  if (!(total > 0.0)) out.mode = 0;
  return out;
}

std::vector<sim::Pole> MatchPoles(const std::vector<sim::Pole>& reference,
                                  const std::vector<sim::Pole>& sampled, size_t modes) {
  std::vector<sim::Pole> out;
  for (size_t i = 0; i < modes && i < reference.size(); ++i) {
    out.push_back(sim::NearestPole(sampled, reference[i]));
  }
  return out;
}

}  // namespace dofc::design

namespace dofc::design {

DelayMargin ComputeDelayMargin(const sim::DiscretePlant& plant, const Gains& gains,
                               const std::vector<sim::Pole>& reference, int max_delay_steps,
                               const Eigen::VectorXd& omega_rad_s) {
  DelayMargin m;
  m.rate_hz = 1.0 / plant.period_s();
  int unstable_seen = 0;
  const auto n = static_cast<Eigen::Index>(gains.rate.rows());
  for (int d = 0; d <= max_delay_steps; ++d) {
    const SampledPrediction p = PredictSampledLoop(plant, gains, d);
    DelayPoint pt;
    pt.delay_steps = d;
    pt.spectral_radius = p.spectral_radius;
    // Follow each controlled pole from the previous delay (delay states add poles near z = 0).
    const std::vector<sim::Pole>& from =
        m.curve.empty() ? reference : m.curve.back().controlled;
    pt.controlled = MatchPoles(from, p.poles, from.size());
    if (!p.stable()) {
      // Every term d periods old: the uniform-delay loop as DelayedLoopMatrix builds it.
      pt.worst = DominantModeOf(plant, gains, Eigen::MatrixXi::Constant(n, n, d), d, p.worst_z,
                                omega_rad_s);
      if (std::isfinite(std::abs(p.worst_z)) && std::abs(p.worst_z) > 0.0) {
        pt.worst_pole_frequency_rad_s = std::abs(std::log(p.worst_z) * m.rate_hz);
      }
    }
    m.curve.push_back(pt);
    if (p.stable()) {
      if (unstable_seen == 0) m.max_stable_delay_steps = d;
    } else {
      ++unstable_seen;
    }
  }
  m.beyond_search = unstable_seen == 0;
  return m;
}

}  // namespace dofc::design
