#pragma once

#include <complex>
#include <vector>

#include "design/gain_synthesis.hpp"
#include "sim/delayed_loop.hpp"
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
  std::complex<double> worst_z;  ///< The eigenvalue of largest modulus.
  Eigen::Index dim = 0;          ///< Order of the loop matrix (plant + delay states).
  bool stable() const { return spectral_radius < 1.0; }
};

/// The structural mode that dominates an eigenvector of the sampled loop.
struct DominantMode {
  int mode = 0;                 ///< 1-based mode index; 0 if no modal state dominates.
  double share = 0.0;           ///< Its share of the eigenvector's modal energy, 0..1.
  double frequency_rad_s = 0.0; ///< Its open-loop natural frequency [rad/s].
};

/// Which mode dominates the eigenvector of the loop's eigenvalue `z` (one inverse iteration on
/// the loop matrix of `plant`, `gains`, `delays`): the modal energy omega_i^2 |q_i|^2 + |q_i'|^2
/// of each of the plant's modes in the eigenvector, largest share wins.
/// `omega_rad_s`: the plant's modal frequencies (at least plant.continuous().modes entries).
DominantMode DominantModeOf(const sim::DiscretePlant& plant, const Gains& gains,
                            const Eigen::MatrixXi& delays, int max_age_steps,
                            std::complex<double> z, const Eigen::VectorXd& omega_rad_s);

/// Predicts the sampled loop on the plant `plant` (already discretised at the rate).
SampledPrediction PredictSampledLoop(const sim::DiscretePlant& plant, const Gains& gains,
                                     int delay_steps);

/// As above with a delay per term: `delays(i, j)` periods between station j's measurement and
/// its effect through pair i's command (sim::DelayedDofcLaw); terms older than max_age_steps
/// are left out. `delay_steps` of the result is the largest entry.
SampledPrediction PredictSampledLoop(const sim::DiscretePlant& plant, const Gains& gains,
                                     const Eigen::MatrixXi& delays, int max_age_steps);

/// For each of the first `modes` continuous closed-loop poles `reference` (ascending), the
/// sampled-loop pole that continues it (nearest).
std::vector<sim::Pole> MatchPoles(const std::vector<sim::Pole>& reference,
                                  const std::vector<sim::Pole>& sampled, size_t modes);

}  // namespace dofc::design

namespace dofc::design {

/// The sampled loop's behaviour as the loop delay grows, one period at a time.
struct DelayPoint {
  int delay_steps = 0;
  double spectral_radius = 0.0;
  std::vector<sim::Pole> controlled;  ///< The continuations of the n controlled modes' poles.
  /// Where the loop is unstable (spectral radius >= 1): the mode that dominates the eigenvector
  /// of the eigenvalue of largest modulus (controlled or not), and that pole's continuous
  /// frequency |ln z| f [rad/s]; mode 0 where the loop is stable.
  DominantMode worst;
  double worst_pole_frequency_rad_s = 0.0;
};
struct DelayMargin {
  double rate_hz = 0.0;
  int max_stable_delay_steps = -1;  ///< Largest d with every delay 0..d stable; -1: none.
  bool beyond_search = false;       ///< Stable for every delay searched (max_delay_steps).
  std::vector<DelayPoint> curve;    ///< d = 0 .. max_delay_steps, every one.
  double max_stable_delay_s() const { return max_stable_delay_steps / rate_hz; }
  /// The first unstable point of the curve (max_stable_delay_steps + 1), or nullptr.
  const DelayPoint* first_unstable() const {
    const auto at = static_cast<size_t>(max_stable_delay_steps + 1);
    return !beyond_search && at < curve.size() ? &curve[at] : nullptr;
  }
};

/// Sweeps d = 0 .. max_delay_steps (every one) for the loop on `plant` (already discretised at
/// the rate). `reference`: the continuous closed-loop poles of the controlled modes (to follow
/// them); `omega_rad_s`: the plant's modal frequencies (to name the mode that goes unstable).
DelayMargin ComputeDelayMargin(const sim::DiscretePlant& plant, const Gains& gains,
                               const std::vector<sim::Pole>& reference, int max_delay_steps,
                               const Eigen::VectorXd& omega_rad_s);

}  // namespace dofc::design
