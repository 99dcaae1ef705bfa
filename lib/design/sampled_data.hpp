#pragma once

#include <vector>

#include "design/gain_synthesis.hpp"
#include "sim/discrete_plant.hpp"
#include "sim/pole_identification.hpp"

namespace dofc::design {

/// The DOFC loop as the network runs it: the plant sampled every 1/rate_hz seconds with a zero-
/// order hold, u_k = -C1 z1_{k-d} - C2 z2_{k-d}.
struct SampledPrediction {
  double rate_hz = 0.0;
  int delay_steps = 0;
  std::vector<sim::Pole> poles;  ///< Continuous equivalents s = ln(z) f, ascending frequency.
  double spectral_radius = 0.0;  ///< max |z|; < 1 means the sampled loop is stable.
  bool stable() const { return spectral_radius < 1.0; }
};

/// Predicts the sampled loop on the plant `plant` (already discretised at the rate).
SampledPrediction PredictSampledLoop(const sim::DiscretePlant& plant, const Gains& gains,
                                     int delay_steps);

/// For each of the first `modes` continuous closed-loop poles `reference` (ascending), the
/// sampled-loop pole that continues it (nearest).
std::vector<sim::Pole> MatchPoles(const std::vector<sim::Pole>& reference,
                                  const std::vector<sim::Pole>& sampled, size_t modes);

}  // namespace dofc::design
