#pragma once

#include <functional>
#include <string>
#include <vector>

#include "design/designer.hpp"
#include "design/sampled_data.hpp"

namespace dofc::design {

/// The loop as it flies: rate, per-term network delays and the data-age limit.
struct SampledLoopSpec {
  double rate_hz = 0.0;  ///< Loop rate [Hz], > 0.
  /// Per-term delays [periods] (n x n) at a given rate, from delays that are constant in
  /// seconds (a fault plan's); empty function: no delay.
  std::function<Eigen::MatrixXi(double rate_hz)> delays;
  double max_data_age_s = 1e300;  ///< Terms whose data are older are left out [s].
  /// The delays (n x n) and the age limit in whole periods at `rate`.
  Eigen::MatrixXi DelaysAt(double rate, Eigen::Index n) const;
  int MaxAgeStepsAt(double rate) const;
};

/// The sampled-data condition of the stability certificate: the exact zero-order-hold loop at
/// the rate, with pair masses, sensor lag, (uncompensated) actuators and the per-term delays,
/// is stable iff its spectral radius is < 1.
struct SampledCertificate {
  double rate_hz = 0.0;
  int delay_steps = 0;           ///< The largest per-term delay [periods].
  double spectral_radius = 0.0;  ///< max |z| of the loop matrix (inf if not finite).
  bool stable = false;
  Eigen::Index dim = 0;          ///< Order of the loop matrix.
  /// When unstable: the mode whose pole leaves the unit circle (dominates the eigenvector of the
  /// eigenvalue of largest modulus) and that pole's continuous equivalent.
  DominantMode worst;
  double worst_pole_frequency_rad_s = 0.0;
  double worst_pole_damping_ratio = 0.0;
  /// When unstable: what would make the loop stable, rate-independent fixes first (each
  /// checked on the sampled loop, not guessed). Empty if none was found or searched.
  std::vector<std::string> fixes;
  SampledPrediction prediction;  ///< Its poles.
};

/// The design's plant discretised exactly at `rate_hz` (the same plant the testbed flies with
/// the EXACT integrator, at most `closed_loop.full_limit` modes).
sim::DiscretePlant SampledPlantOf(const DesignProblem& problem, const DesignResult& result,
                                  double rate_hz);

/// Checks the sampled loop of `result` at `spec`. When it is unstable and `search_fixes`,
/// also looks for fixes, in this order: (1) the conditioning criterion's stations, if they
/// differ and their design is stable at the rate; (2) the largest uniform scale of the targets
/// (Lambda*, Omega-bar) in [1e-12, 1) with a stable loop (bisection in log scale, 12 steps); (3) the smallest
/// rate 2^k x rate_hz, k = 1..6, with a stable loop (delays kept constant in seconds). Fix
/// search is skipped for loops above kFixSearchDim states (it would cost minutes).
/// @throws std::invalid_argument if spec.rate_hz is not finite and > 0.
SampledCertificate CertifySampledLoop(const DesignProblem& problem, const DesignResult& result,
                                      const SampledLoopSpec& spec, bool search_fixes = true);
inline constexpr Eigen::Index kFixSearchDim = 600;

/// One line for stderr: rate, spectral radius, mode, fixes.
std::string SampledFailureText(const SampledCertificate& c);

}  // namespace dofc::design
