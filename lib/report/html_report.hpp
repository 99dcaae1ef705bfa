#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace dofc::report {

/// What a testbed run left behind, as the HTML report needs it.
struct RunData {
  nlohmann::json report;  ///< report.json of the run.
  nlohmann::json plant;   ///< plant.json (latency histogram, age histogram, events).
  std::vector<double> time_s;                 ///< One entry per step (trajectory.csv).
  std::vector<double> energy;                 ///< Eq. 2.66 per step.
  std::vector<std::vector<double>> modal;     ///< [mode][step] modal displacement x_i.
  std::vector<std::vector<double>> force;     ///< [pair][step] applied force [N].
};

/// The report as one self-contained HTML document: inline CSS and SVG, no script, no external
/// reference, so it opens from disk and fetches nothing. Figures (svg ids): fig-energy (E(t),
/// log scale, thesis Fig. 2.2), fig-modes-same (every modal response on one scale, Fig. 2.3),
/// fig-mode-<i> inside #fig-modes-own (each on its own scale, Fig. 2.4), fig-forces,
/// fig-latency (sample -> command histogram), fig-age (age of the applied commands),
/// fig-loss (per link: injected drops, steps that never arrived), fig-timeline (faults,
/// epochs, watchdog events); tables: scenario and certificate, damping per mode, nodes.
/// Series longer than 1600 points are decimated (bucket min/max), so the file stays small for
/// long runs (a 1e6-step run: ~1 MB).
std::string HtmlReport(const RunData& data);

/// A fixed-bin histogram of `values` as the report reads it: {"edges": 41 values, "counts": 40,
/// "beyond_last_edge": n} over [0, 1.2 x the 99.9th percentile], the last bin also holding
/// everything beyond. Empty arrays for no values.
nlohmann::json HistogramJson(std::vector<double> values);

/// Writes HtmlReport(data) to `path`. @throws std::runtime_error naming the path if it cannot.
void WriteHtmlReport(const RunData& data, const std::string& path);

}  // namespace dofc::report
