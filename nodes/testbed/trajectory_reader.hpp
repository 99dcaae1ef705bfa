#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <string>

namespace dofc::nodes {

/// Reads trajectory.csv (TrajectoryStream's columns; the unit-less names of earlier versions
/// too) one row at a time, in constant memory: for reports of runs of any length. A last line
/// without its '\n' (the plant killed while writing) is skipped and counted in partial_rows().
class TrajectoryReader {
 public:
  /// Opens `path` and reads its header.
  /// @throws std::runtime_error naming the file if it cannot be read or has no header.
  explicit TrajectoryReader(std::string path);

  int64_t modes() const { return modes_; }
  int64_t pairs() const { return pairs_; }
  /// Cells a row: 3 + 2 modes + pairs.
  size_t width() const { return static_cast<size_t>(3 + 2 * modes_ + pairs_); }
  const std::string& path() const { return path_; }

  /// Calls `row(k, cells)` for every whole row from the file's start (k = 0, 1, ...; cells:
  /// width() values: step, time_s, energy_J, x.., v.., u..). Returns the rows read. Can be
  /// called again (each call reads the file anew).
  /// @throws std::runtime_error naming the file and line of a cell that is not a number or a
  /// row with the wrong number of cells.
  int64_t ForEachRow(const std::function<void(int64_t, std::span<const double>)>& row);
  /// Whole rows in the file (a pass that parses nothing).
  int64_t CountRows() const;
  /// A trailing line without '\n' seen by the last pass (0 or 1).
  int partial_rows() const { return partial_rows_; }

 private:
  std::string path_;
  int64_t modes_ = 0, pairs_ = 0;
  int partial_rows_ = 0;
};

}  // namespace dofc::nodes
