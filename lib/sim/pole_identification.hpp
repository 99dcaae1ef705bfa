#pragma once

#include <Eigen/Core>
#include <complex>
#include <string>
#include <vector>

namespace dofc::sim {

/// A continuous-time pole s with its damping ratio -Re s / |s| and natural frequency |s|.
struct Pole {
  std::complex<double> s;
  double damping_ratio = 0.0;
  double frequency_rad_s = 0.0;
};

/// Continuous poles s = ln(z) / T of the discrete eigenvalues of `f`, oscillatory ones (Im > 0)
/// and real ones, ascending by frequency.
std::vector<Pole> DiscreteToContinuousPoles(const Eigen::MatrixXd& f, double period_s);

/// As above from discrete eigenvalues `z` already computed (one eigen-decomposition for both the
/// poles and the spectral radius).
std::vector<Pole> DiscreteToContinuousPoles(const Eigen::VectorXcd& z, double period_s);

/// Identifies the poles of a free (unforced) sampled response: the least-squares one-step map
/// X_{1..K} = F X_{0..K-1} of the recorded states (columns), then DiscreteToContinuousPoles(F).
/// Columns after the response has decayed below `floor` times its initial norm are ignored.
/// Preconditions: states has at least rows + 1 columns.
std::vector<Pole> IdentifyPoles(const Eigen::MatrixXd& states, double period_s,
                                double floor = 1e-9);

/// As IdentifyPoles for a loop with delays: the least-squares map x_{k+1} = sum over l in
/// `lags` of F_l x_{k-l} (exact for the sampled loop with per-term delays `lags`, e.g. {0, d}
/// for a pure loop delay d), its companion matrix on [x_k .. x_{k-max lag}], and that
/// matrix's poles. Preconditions: lags non-negative, contains 0; enough columns.
std::vector<Pole> IdentifyPolesWithLags(const Eigen::MatrixXd& states, double period_s,
                                        const std::vector<int>& lags, double floor = 1e-9);

/// Damping ratio of mode `mode` from its energy envelope: e(k) = (v^2 + w^2 x^2) / 2 of the
/// modal states (rows mode and modes + mode of `states`, 2 modes x K), least-squares slope s of
/// log e over the samples above 1e-12 of its peak, zeta = -s / (2 w). Model-free: it holds for
/// a time-varying loop (loss, holds, epoch changes) where IdentifyPoles does not; coupling to
/// other modes shows as ripple, averaged out over many periods. NaN if fewer than 3 samples.
double EnvelopeDampingRatio(const Eigen::MatrixXd& states, Eigen::Index mode,
                            double omega_rad_s, double period_s);

/// One mode's closed-loop pole from its own record: the least-squares one-step map
/// [w q; q']_{k+1} = F [w q; q']_k (2 x 2) of mode `mode`'s coordinates (rows mode and
/// modes + mode of `states`, 2 modes x K; q scaled by `omega_rad_s` so that F's eigenvectors are
/// well conditioned), and F's eigenvalue of positive imaginary part. Exact for a mode the loop
/// leaves decoupled (DOFC's modal law on its controlled modes, without spillover); coupling to
/// other modes shows as `residual` = ||X1 - F X0|| / ||X1|| (it mostly averages out of the
/// fit; compare the fits of parts of the record for the spread of the damping). Samples after
/// the mode's state decayed below 1e-9 of its peak are left out. `ok` false (with a `note`) when
/// fewer than 8 samples remain or F has no oscillatory pair.
struct ModalFit {
  bool ok = false;
  std::string note;
  Pole pole;
  double residual = 0.0;
  Eigen::Index samples = 0;
};
ModalFit FitModePole(const Eigen::MatrixXd& states, Eigen::Index mode, double omega_rad_s,
                     double period_s);

/// The pole of `candidates` closest to `target` (relative distance |s - t| / |t|).
Pole NearestPole(const std::vector<Pole>& candidates, const Pole& target);

}  // namespace dofc::sim
