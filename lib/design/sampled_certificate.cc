#include "design/sampled_certificate.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "model/input_error.hpp"

namespace dofc::design {
namespace {

SampledPrediction Predict(const DesignProblem& p, const DesignResult& r, const Gains& gains,
                          const SampledLoopSpec& spec, double rate_hz) {
  const auto n = static_cast<Eigen::Index>(r.stations.size());
  return PredictSampledLoop(SampledPlantOf(p, r, rate_hz), gains, spec.DelaysAt(rate_hz, n),
                            spec.MaxAgeStepsAt(rate_hz));
}

std::string Values(const std::vector<double>& v, double scale) {
  std::vector<std::string> out;
  for (double x : v) out.push_back(fmt::format("{:.3g}", x * scale));
  return fmt::format("{}", fmt::join(out, ","));
}

// (1) The conditioning criterion's stations, if they differ and fly.
void TryConditioning(const DesignProblem& p, const DesignResult& r, const SampledLoopSpec& spec,
                     std::vector<std::string>& fixes) {
  const PlacementScore* cond = nullptr;
  for (const auto& s : r.placements) {
    if (s.criterion == Criterion::kConditioning) cond = &s;
  }
  if (cond == nullptr || cond->stations == r.stations) return;
  DesignProblem q = p;
  q.stations = cond->stations;
  q.place = 0;
  try {
    const DesignResult alt = RunDesign(q);
    if (!alt.certificate.stable) return;
    const SampledPrediction s = Predict(q, alt, alt.gains, spec, spec.rate_hz);
    if (!s.stable()) return;
    fixes.push_back(fmt::format(
        "{} (stations {{{}}}: sigma_min(Theta_I) {:.3g} instead of {:.3g}, spectral radius "
        "{:.4g} at {:g} Hz)",
        r.placed ? "use --criterion conditioning (scenario: pairs { criterion: CONDITIONING })"
                 : "move the pairs to the conditioning criterion's stations",
        fmt::join(cond->stations, ","), alt.gains.theta.sigma_min, r.gains.theta.sigma_min,
        s.spectral_radius, spec.rate_hz));
  } catch (const model::InputError&) {
  }
}

// (2) The largest uniform scale of the targets that flies.
void TryLowerTargets(const DesignProblem& p, const DesignResult& r, const SampledLoopSpec& spec,
                     std::vector<std::string>& fixes) {
  auto stable_at = [&](double alpha) {
    Gains g = r.gains;
    g.rate *= alpha;
    g.displacement *= alpha;
    return Predict(p, r, g, spec, spec.rate_hz).stable();
  };
  double lo = 1e-12, hi = 1.0;
  if (!stable_at(lo)) return;  // not a matter of gain size
  for (int it = 0; it < 12; ++it) {
    const double mid = std::sqrt(lo * hi);
    (stable_at(mid) ? lo : hi) = mid;
  }
  std::string what;
  if (!p.added_damping.empty()) {
    what = fmt::format("--added-damping {}", Values(p.added_damping, lo));
  } else {
    what = fmt::format("--rate-diag {}", Values(p.rate_diag, lo));
  }
  if (!p.displacement_diag.empty()) {
    what += fmt::format(" --displacement-diag {}", Values(p.displacement_diag, lo));
  }
  fixes.push_back(fmt::format("lower the targets to at most {:.3g} x the requested ({})", lo, what));
}

// (3) A faster loop.
void TryFasterRate(const DesignProblem& p, const DesignResult& r, const SampledLoopSpec& spec,
                   std::vector<std::string>& fixes) {
  for (int k = 1; k <= 6; ++k) {
    const double rate = spec.rate_hz * std::ldexp(1.0, k);
    if (Predict(p, r, r.gains, spec, rate).stable()) {
      fixes.push_back(fmt::format("raise the rate to >= {:g} Hz (stable there; {:g} Hz is not)",
                                  rate, rate / 2.0));
      return;
    }
  }
}

}  // namespace

Eigen::MatrixXi SampledLoopSpec::DelaysAt(double rate, Eigen::Index n) const {
  if (!delays) return Eigen::MatrixXi::Zero(n, n);
  return delays(rate);
}

int SampledLoopSpec::MaxAgeStepsAt(double rate) const {
  return static_cast<int>(std::min(1e6, std::floor(max_data_age_s * rate + 1e-9)));
}

sim::DiscretePlant SampledPlantOf(const DesignProblem& p, const DesignResult& r, double rate_hz) {
  sim::PlantOptions po;
  po.pair_mass_kg = p.closed_loop.pair_mass_kg;
  po.sensor_lag_beta_per_s = p.closed_loop.sensor_lag_beta_per_s;
  if (!p.closed_loop.actuator.compensated) {
    po.actuator_beta1_per_s = p.closed_loop.actuator.beta1_per_s;
    po.actuator_beta2_per_s2 = p.closed_loop.actuator.beta2_per_s2;
  }
  const Eigen::Index modes = std::min<Eigen::Index>(r.basis.count(), p.closed_loop.full_limit);
  return sim::DiscretePlant(sim::BuildPlant(p.structure, r.basis, r.stations, po, modes),
                            1.0 / rate_hz);
}

SampledCertificate CertifySampledLoop(const DesignProblem& p, const DesignResult& r,
                                      const SampledLoopSpec& spec, bool search_fixes) {
  if (!(std::isfinite(spec.rate_hz) && spec.rate_hz > 0.0)) {
    throw std::invalid_argument(
        fmt::format("CertifySampledLoop: rate {} Hz, expected finite and > 0", spec.rate_hz));
  }
  SampledCertificate c;
  c.rate_hz = spec.rate_hz;
  const auto n = static_cast<Eigen::Index>(r.stations.size());
  const sim::DiscretePlant plant = SampledPlantOf(p, r, spec.rate_hz);
  const Eigen::MatrixXi delays = spec.DelaysAt(spec.rate_hz, n);
  const int max_age = spec.MaxAgeStepsAt(spec.rate_hz);
  c.prediction = PredictSampledLoop(plant, r.gains, delays, max_age);
  c.delay_steps = c.prediction.delay_steps;
  c.spectral_radius = c.prediction.spectral_radius;
  c.stable = c.prediction.stable();
  c.dim = c.prediction.dim;
  if (c.stable) return c;
  const std::complex<double> z = c.prediction.worst_z;
  if (std::isfinite(std::abs(z)) && std::abs(z) > 0.0) {
    const std::complex<double> s = std::log(z) * spec.rate_hz;
    c.worst_pole_frequency_rad_s = std::abs(s);
    c.worst_pole_damping_ratio = std::abs(s) > 0.0 ? -s.real() / std::abs(s) : 0.0;
  }
  if (c.dim <= 4 * kFixSearchDim) {
    c.worst = DominantModeOf(plant, r.gains, delays, max_age, z, r.basis.omega_rad_s);
  }
  if (search_fixes && c.dim <= kFixSearchDim) {
    TryConditioning(p, r, spec, c.fixes);
    TryLowerTargets(p, r, spec, c.fixes);
    TryFasterRate(p, r, spec, c.fixes);
  }
  return c;
}

std::string SampledFailureText(const SampledCertificate& c) {
  std::string mode =
      c.worst.mode > 0
          ? fmt::format("mode {} ({:.4g} rad/s open loop, {:.0f} % of the unstable eigenvector's "
                        "modal energy) leaves the unit circle",
                        c.worst.mode, c.worst.frequency_rad_s, 100.0 * c.worst.share)
          : std::string("the eigenvalue of largest modulus belongs to no structural mode "
                        "(delay, lag or actuator states)");
  std::string out = fmt::format(
      "the sampled loop at {:g} Hz{} is unstable: spectral radius {:.4g} >= 1; {}", c.rate_hz,
      c.delay_steps > 0 ? fmt::format(" with delays up to {} periods", c.delay_steps) : "",
      c.spectral_radius, mode);
  if (!c.fixes.empty()) {
    out += fmt::format("; fixes: {}", fmt::join(c.fixes, "; or "));
  } else if (c.dim > kFixSearchDim) {
    out += fmt::format("; no fix searched ({} loop states)", c.dim);
  } else {
    out += "; no fix found among the conditioning criterion, lower targets and up to 64 x the rate";
  }
  return out;
}

}  // namespace dofc::design
