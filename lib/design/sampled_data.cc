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

std::vector<sim::Pole> MatchPoles(const std::vector<sim::Pole>& reference,
                                  const std::vector<sim::Pole>& sampled, size_t modes) {
  std::vector<sim::Pole> out;
  for (size_t i = 0; i < modes && i < reference.size(); ++i) {
    out.push_back(sim::NearestPole(sampled, reference[i]));
  }
  return out;
}

}  // namespace dofc::design
