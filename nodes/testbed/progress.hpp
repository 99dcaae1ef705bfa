#pragma once

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>

#include "dofc.h"  // dofc_wire_NodeProgress

namespace dofc::nodes {

/// The live status line of one testbed run, at most 80 columns:
///   [label] t 2.41/8.00s  30% 100Hz lat 868/2000us late 0 miss 3 ep 1 E/E0 0.41
/// simulated time, percent done, the loop rate achieved ("--" until measured), latency p50/p99
/// so far ("n/a" without a sample), late and missing counts, the gain epoch in force and the
/// energy relative to the start; the label is cut (~) to keep the 80 columns. On a terminal one
/// line redrawn in place (at most 10 times a second); otherwise (CI logs) a plain line at every 10
/// % of the run — or every second with `verbose` — so logs stay readable. Nothing at all when
/// quiet.
class Progress {
 public:
  enum class Verbosity { kQuiet, kNormal, kVerbose };
  /// @param out where to print (stderr); a terminal is detected with isatty.
  Progress(std::FILE* out, Verbosity verbosity, std::string label, int64_t steps,
           double rate_hz);
  /// The plant's status: its step, epoch and live figures (NodeStatus.progress, checked by
  /// StatusValidator). Cheap when nothing is due.
  void Update(int64_t step, uint32_t epoch, const dofc_wire_NodeProgress& live);
  /// Ends the line (terminal) or prints the last one, at the run's last step `step`.
  void Finish(int64_t step);
  /// A phase after the loop (the report's steps), on its own line with the label; nothing when
  /// quiet.
  void Note(const std::string& what) const;
  bool tty() const { return tty_; }
  /// The line as it would be printed now.
  std::string Line() const;

 private:
  std::FILE* out_;
  Verbosity verbosity_;
  bool tty_;
  std::string label_;
  int64_t steps_;
  double rate_hz_;
  int64_t step_ = 0;
  uint32_t epoch_ = 0;
  dofc_wire_NodeProgress live_{};
  double e0_ = 0.0;
  int last_decile_ = -1;
  bool printed_ = false;
  std::chrono::steady_clock::time_point last_print_, rate_since_;
  int64_t rate_step_ = 0;
  double achieved_hz_ = 0.0;
};

}  // namespace dofc::nodes
