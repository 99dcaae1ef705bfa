#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace dofc::nodes {

/// What the verdict needs of the energy column (thesis eq. 2.66, one value a row), gathered in
/// one pass: the peaks over the first and the last tenth of the rows and the first row above
/// 1.01 x the first tenth's peak.
struct EnergyProfile {
  int64_t rows = 0;
  double initial_j = 0.0, final_j = 0.0;
  double first_tenth_peak_j = 0.0, last_tenth_peak_j = 0.0;
  int64_t first_above_row = -1;  ///< -1: none.
  /// The profile of a whole series (for tests and in-memory callers).
  static EnergyProfile Of(const std::vector<double>& energy_j);
};

/// Everything the report step takes from trajectory.csv, read as a stream (TrajectoryReader) in
/// memory bounded whatever the run's length and time linear in it: a counting pass, a parsing
/// pass and, for long runs, a third pass for the figures' rows.
///  - the energy profile (EnergyProfile) over every row;
///  - the modal states and applied forces of the first min(rows, kMaxIdentifyRows) rows, for
///    the identification (a run's transient is at its start; identify_rows says how many);
///  - the figures' series: every row up to kMaxSeriesRows rows; beyond, the rows where some
///    series (energy, a modal displacement, a force) has its minimum or maximum within one of
///    kSeriesBuckets equal buckets of rows (what report::Decimate keeps of the whole series).
struct TrajectoryDigest {
  static constexpr int64_t kMaxIdentifyRows = 50'000;
  static constexpr int64_t kMaxSeriesRows = 20'000;
  static constexpr int64_t kSeriesBuckets = 800;

  int64_t modes = 0, pairs = 0;
  int64_t rows = 0;      ///< Whole rows in the file.
  int partial_rows = 0;  ///< A cut last line (the plant killed while writing), skipped.
  EnergyProfile energy;
  int64_t identify_rows = 0;  ///< Columns of `states`.
  Eigen::MatrixXd states;     ///< 2 modes x identify_rows.
  Eigen::MatrixXd forces;     ///< pairs x (identify_rows - 1).
  bool series_decimated = false;
  std::vector<double> time_s, energy_j;
  std::vector<std::vector<double>> modal, force;  ///< [mode][i], [pair][i], i as time_s.

  /// Reads `path`; `with_series` false skips the figures' series.
  /// @throws std::runtime_error (TrajectoryReader's) naming the file and line of a bad cell.
  static TrajectoryDigest Read(const std::string& path, bool with_series);
};

}  // namespace dofc::nodes
