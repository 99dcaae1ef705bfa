#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "design/sampled_data.hpp"
#include "testbed/node_summaries.hpp"
#include "testbed/run_model.hpp"
#include "testbed/trajectory_digest.hpp"

namespace dofc::nodes {

/// What report.json says about each controlled mode, measured from the recorded run.
struct ModeMeasurement {
  int mode = 0;                  ///< 1-based.
  double frequency_rad_s = 0.0;  ///< Of the predicted sampled-loop pole.
  double predicted_damping_ratio = 0.0;
  double continuous_damping_ratio = 0.0;
  std::optional<double> measured_damping_ratio;    ///< nullopt: not measurable (see note).
  std::optional<double> identified_damping_ratio;  ///< From the identified loop.
  std::optional<double> envelope_damping_ratio;    ///< From the mode's energy envelope.
  std::optional<double> modal_fit_damping_ratio;   ///< sim::FitModePole on the mode's record.
  /// The measured value's uncertainty (absolute, damping ratio): the largest difference between
  /// the estimate from the whole record and the same estimate from its first and last 60 %
  /// (an empirical spread, not a bound); nullopt for "envelope" and when nothing was measured.
  std::optional<double> measured_uncertainty;
  std::string measured_by;  ///< "identified", "modal_fit", "envelope" or "" (not measured).
  std::optional<double> measured_frequency_rad_s;
  std::string note;  ///< Why measured is null, or "" when it is a number.
};

/// The measured modes of a run and how they were obtained.
struct ModesReport {
  std::vector<ModeMeasurement> modes;
  std::string method;  ///< "identified", "modal_fit", "envelope", "mixed" (per mode) or "none".
  std::string why;     ///< Why that method (time-varying loop, plant states not recorded, ...).
  nlohmann::json identification;  ///< Residuals, samples, identified gains (or the failure note).
};

/// The controlled modes' damping: predicted (the matched poles of `predicted`, the sampled loop
/// with the run's constant delays) and measured from the record `states` (2r x K+1 modal
/// states) and `forces` (n x K applied): the poles of the loop identified by
/// sim::IdentifyLoop for a time-invariant loop whose plant state is all recorded (no sensor lag
/// or actuator states) and whose law fits (relative residual <= 5 %), per mode only where the
/// record determines it: the identifications of the record's first and last 60 % give the same
/// damping ratio (within kSplitTolerance). A residual near rounding does not show this: the
/// identified loop has 2r + 2n max D states, and a free decay of many modes fits it to 1e-12
/// with poles that are wrong (32 pairs on a 64-mode chain: 0.0016 for 0.0234). Where it does
/// not, the mode's own one-step fit (sim::FitModePole) when its fits on the two parts differ
/// from the whole record's by at most kModalFitMaxRelativeUncertainty of the value; for a
/// time-varying loop or a law that does not
/// fit, each mode's energy envelope (when the record spans half a period of the mode and 20
/// samples). A mode the data do not excite, or a record that cannot determine it, gets a null
/// measurement and a note that says why and what was found. Time and memory linear in K; the
/// eigenproblems have the prediction's order.
/// Identified damping ratios of the two parts of the record may differ from the whole
/// record's by at most this (relative to it) plus kSplitFloor, or the mode is not determined.
inline constexpr double kSplitTolerance = 0.02;
inline constexpr double kSplitFloor = 1e-4;
/// A modal fit is the measurement only when its parts' spread is at most this fraction of its
/// damping ratio.
inline constexpr double kModalFitMaxRelativeUncertainty = 0.3;

ModesReport MeasureModes(const RunModel& model, const sim::DiscretePlant& plant,
                         const design::SampledPrediction& predicted,
                         const Eigen::MatrixXi& delays, const Eigen::MatrixXd& states,
                         const Eigen::MatrixXd& forces, bool time_varying);

/// One entry of report.json `modes`: mode, frequency, predicted_damping_ratio,
/// measured_damping_ratio (null with measured_note when not measurable), measured_by,
/// measured_uncertainty, identified_/modal_fit_/envelope_ damping ratios, measured_frequency,
/// continuous_damping_ratio.
nlohmann::json ModeToJson(const ModeMeasurement& mode);

/// The run's verdict (report.json `verdict`).
struct Verdict {
  bool predicted_stable = false;
  /// "decaying", "not_decaying", "diverged", "interlocked", "at_rest", "not_started",
  /// "interrupted".
  std::string observed;
  std::optional<bool> agrees;  ///< Prediction vs observation; nullopt when nothing to compare.
  std::string reason;
  std::optional<int64_t> step;  ///< The step where it happened (trip, divergence), if any.
  /// True when the run must not exit 0: diverged or interlocked.
  bool failed() const { return observed == "diverged" || observed == "interlocked"; }
  nlohmann::json ToJson() const;
};

/// Judges the run from the energy column's profile (one entry a recorded step), the plant's
/// interlock summary (plant.json `interlock`; nullptr: no plant.json), whether it was interrupted
/// and why it stopped early (`stop_reason`, e.g. "disk full: ..."; "" for none): interrupted (with
/// stop_reason as the reason, or the steps); interlocked (force trip) or diverged (non-finite state
/// or energy trip, or the energy's peak over the last tenth of the run above 1.01 x the first
/// tenth's); at_rest (no energy ever); decaying (last tenth's peak below the first's); else
/// not_decaying.
Verdict JudgeRun(bool predicted_stable, const EnergyProfile& energy,
                 const InterlockSummary* interlock, bool interrupted,
                 const std::string& stop_reason = "");

}  // namespace dofc::nodes
