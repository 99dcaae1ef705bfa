#pragma once

#include <Eigen/Core>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "testbed/node_summaries.hpp"

namespace dofc::nodes {

/// trajectory.csv written as the run goes: rows are formatted into blocks in the caller's
/// thread and written by a writer thread of its own, so the memory is a few blocks whatever the
/// run's length and the caller never waits on the disk (unless every block is queued; counted in
/// stalls()). The file holds whole rows only: a write that fails (disk full: ENOSPC, or a file
/// size limit: EFBIG with SIGXFSZ ignored) is cut back to the last whole block and the stream
/// stops with Status::kDiskFull; a scenario's size cap (`trajectory { max_size_mb }`) stops it
/// before the row that would pass the cap (Status::kCapped). A process killed meanwhile leaves
/// at most one partial last line (TrajectoryReader skips it and says so).
///
/// Columns (units in the names, for pandas / MATLAB readtable): step, time_s, energy_J,
/// x<i>_m_sqrt_kg (modal displacement of mass-normalised shape i, i = 1..modes),
/// v<i>_m_sqrt_kg_per_s (modal velocity), u<i>_N (force of the i-th pair, i = 1..pairs); every
/// value with 17 significant digits (a reader gets the same doubles back).
///
/// Append/Finish are called from one thread; stats are read by the same thread.
class TrajectoryStream {
 public:
  enum class Status { kOk, kCapped, kDiskFull, kError };
  struct Options {
    std::string path;
    Eigen::Index modes = 0;   ///< r >= 0.
    Eigen::Index pairs = 0;   ///< n >= 0.
    uint64_t max_bytes = 0;   ///< Size cap [bytes]; 0: none.
    size_t block_rows = 256;  ///< Rows per write; >= 1.
    size_t blocks = 8;        ///< Blocks in flight; >= 2.
  };

  /// Creates (truncates) the file and writes the header row.
  /// @throws std::runtime_error naming the path if it cannot be created or written.
  explicit TrajectoryStream(Options options);
  /// Finishes (flushes what is there) if Finish was not called.
  ~TrajectoryStream();
  TrajectoryStream(const TrajectoryStream&) = delete;
  TrajectoryStream& operator=(const TrajectoryStream&) = delete;

  /// Appends one row: step, time [s], energy [J], `state` (>= 2 modes: x then v), `force`
  /// (entries past its size are 0). Never throws; after a non-kOk status it writes nothing more
  /// and returns that status.
  Status Append(int64_t step, double time_s, double energy_j, const Eigen::VectorXd& state,
                const Eigen::VectorXd& force) noexcept;
  /// Writes what is buffered, waits for the writer and closes the file. Returns the final
  /// status. Idempotent.
  Status Finish() noexcept;

  Status status() const noexcept;
  /// Rows accepted (in the file once Finish returned kOk/kCapped; with kDiskFull: rows_written).
  int64_t rows() const noexcept { return rows_; }
  /// Rows known to be in the file (whole blocks written so far, all of them after Finish).
  int64_t rows_written() const noexcept;
  uint64_t bytes_written() const noexcept;
  /// The step of the last row accepted (-1: none).
  int64_t last_step() const noexcept { return last_step_; }
  /// How often Append waited for a free block (the disk slower than the loop).
  int64_t stalls() const noexcept { return stalls_; }
  /// What went wrong ("" when ok): the errno text, the path and what was kept.
  std::string error() const;
  const std::string& path() const { return o_.path; }
  /// plant.json `trajectory`: path, status, rows, bytes, last_step, max_bytes (none: no cap),
  /// stalls, error (none when ok).
  TrajectoryFileSummary Summary() const;

  /// The header line (with '\n').
  static std::string Header(Eigen::Index modes, Eigen::Index pairs);
  /// An upper bound on the bytes of one row (sign, 17 digits, exponent and a comma a cell).
  static uint64_t MaxRowBytes(Eigen::Index modes, Eigen::Index pairs);
  static const char* StatusName(Status s) noexcept;

 private:
  struct Block {
    std::string text;
    int64_t rows = 0;
  };
  void WriterLoop();
  // Writes `b` whole or cuts the file back to its size before it; false on failure.
  bool WriteBlock(const Block& b);
  void Handoff() noexcept;

  Options o_;
  int fd_ = -1;
  std::thread writer_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Block> full_;   // written in order by the writer
  std::vector<Block> free_;  // empty blocks to fill
  Block current_;
  bool finishing_ = false, finished_ = false;
  Status status_ = Status::kOk;   // guarded by mu_ (the writer sets kDiskFull/kError)
  Status local_ = Status::kOk;    // the caller's view (kCapped set here)
  std::string error_;             // guarded by mu_
  uint64_t committed_bytes_ = 0;  // in the file (guarded by mu_)
  int64_t committed_rows_ = 0;    // guarded by mu_
  uint64_t accepted_bytes_ = 0;   // header + every accepted row (caller thread)
  int64_t rows_ = 0, last_step_ = -1, stalls_ = 0;
};

}  // namespace dofc::nodes
