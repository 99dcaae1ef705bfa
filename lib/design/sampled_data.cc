#include "design/sampled_data.hpp"

#include <Eigen/Eigenvalues>

namespace dofc::design {

SampledPrediction PredictSampledLoop(const sim::DiscretePlant& plant, const Gains& gains,
                                     int delay_steps) {
  SampledPrediction out;
  out.rate_hz = 1.0 / plant.period_s();
  out.delay_steps = delay_steps;
  const Eigen::MatrixXd f =
      sim::SampledLoopMatrix(plant, gains.rate, gains.displacement, delay_steps);
  out.poles = sim::DiscreteToContinuousPoles(f, plant.period_s());
  out.spectral_radius =
      Eigen::EigenSolver<Eigen::MatrixXd>(f, false).eigenvalues().cwiseAbs().maxCoeff();
  return out;
}

SampledPrediction PredictSampledLoop(const sim::DiscretePlant& plant, const Gains& gains,
                                     const Eigen::MatrixXi& delays, int max_age_steps) {
  SampledPrediction out;
  out.rate_hz = 1.0 / plant.period_s();
  out.delay_steps = delays.size() > 0 ? delays.maxCoeff() : 0;
  const Eigen::MatrixXd f =
      sim::DelayedLoopMatrix(plant, gains.rate, gains.displacement, delays, max_age_steps);
  out.poles = sim::DiscreteToContinuousPoles(f, plant.period_s());
  out.spectral_radius =
      Eigen::EigenSolver<Eigen::MatrixXd>(f, false).eigenvalues().cwiseAbs().maxCoeff();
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
                               const std::vector<sim::Pole>& reference, int max_delay_steps) {
  DelayMargin m;
  m.rate_hz = 1.0 / plant.period_s();
  int unstable_seen = 0;
  for (int d = 0; d <= max_delay_steps; ++d) {
    const SampledPrediction p = PredictSampledLoop(plant, gains, d);
    DelayPoint pt;
    pt.delay_steps = d;
    pt.spectral_radius = p.spectral_radius;
    // Follow each controlled pole from the previous delay (delay states add poles near z = 0).
    const std::vector<sim::Pole>& from =
        m.curve.empty() ? reference : m.curve.back().controlled;
    pt.controlled = MatchPoles(from, p.poles, from.size());
    m.curve.push_back(pt);
    if (p.stable()) {
      if (unstable_seen == 0) m.max_stable_delay_steps = d;
    } else if (++unstable_seen >= 2) {
      break;
    }
  }
  m.beyond_search = unstable_seen == 0;
  return m;
}

}  // namespace dofc::design
