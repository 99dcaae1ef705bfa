#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <span>
#include <vector>

#include "dofc.h"
#include "runtime/latency_histogram.hpp"
#include "testbed/node_summaries.hpp"

namespace dofc::nodes {

/// The plant's side of a control step, without DDS: which station's command of step k was
/// delivered, the newest command of each station, the actuator watchdog, the data-age rule and
/// the loop's statistics (latency of every command, on time or late). The plant node feeds it
/// the validated commands it takes and asks it for the force vector at the step's end.
///
/// Latency is *uncensored*: every command that is the first of its (station, step) to arrive
/// counts with its arrival time minus the publication time of its step's sensor samples,
/// whether it arrived in time for its step or after the plant closed that step (Apply: then it
/// was late, and is also in late_latency(); so late_latency().count() <= late()). A
/// command overtaken by a newer one of the same station, or older than the kept history of
/// sample times (kSampleHistory steps), is not timed and is counted in untimed().
/// Not thread-safe. After construction nothing allocates except the rare event list.
class CommandCollector {
 public:
  struct Options {
    std::vector<int> stations;  ///< The pairs' stations, in the command vector's order (n).
    bool realtime = true;       ///< Realtime: collect until the deadline; lockstep: until sent.
    int64_t watchdog_ns = 500'000'000;  ///< A station silent this long gets zero force.
    int max_age_steps = 100;            ///< Data-age rule: k - sample_step above it: zero force.
  };
  /// What Apply decided for one station.
  struct Event {
    int64_t step;
    int station;
    const char* what;  ///< "watchdog_zero" | "command_resumed"
  };
  static constexpr int64_t kSampleHistory = 1024;

  /// @throws std::invalid_argument if stations is empty or has duplicates, or max_age_steps < 0.
  explicit CommandCollector(Options options);

  /// Step k begins: its sensor samples went out at `sample_mono_ns` (CLOCK_MONOTONIC); its
  /// commands are in time until Apply closes the step. Steps must increase.
  void BeginStep(int64_t k, int64_t sample_mono_ns) noexcept;
  /// A validated command taken at `recv_mono_ns`; commands of unknown stations are ignored.
  void Deliver(const dofc_wire_Command& c, int64_t recv_mono_ns) noexcept;
  /// Whether collection of step k can end early. Realtime: every station's command of step k
  /// is here. Lockstep: every station not given up on has *sent* step k (`arrived_step[i]`, the
  /// newest step that arrived from DDS for station i, whatever the fault injector then does).
  bool Complete(std::span<const int64_t> arrived_step) const noexcept;
  /// Ends step k: `u` (n) gets each station's newest command if the watchdog and the data-age
  /// rule allow, else 0; counters and events are updated. Returns the epoch of the first applied
  /// command (0: none applied).
  uint32_t Apply(int64_t now_mono_ns, std::span<const int64_t> arrived_step, Eigen::VectorXd& u);

  Eigen::Index pairs() const { return static_cast<Eigen::Index>(stations_.size()); }
  int station(size_t i) const { return stations_[i]; }

  /// Latency of every timed command (sensor published -> command taken) and of the late ones.
  const runtime::LatencyHistogram& latency() const { return latency_; }
  const runtime::LatencyHistogram& late_latency() const { return late_latency_; }
  int64_t late() const { return late_; }  ///< (step, station) whose command missed the deadline
  int64_t missing() const { return missing_; }  ///< zero force applied for lack of a command
  int64_t held() const { return held_; }        ///< an older command applied (realtime)
  int64_t stale() const { return stale_; }      ///< commands that arrived after their step
  int64_t too_old() const { return too_old_; }  ///< refused by the data-age rule
  int64_t untimed() const { return untimed_; }
  const std::vector<int64_t>& age_histogram() const { return age_hist_; }
  const std::vector<Event>& events() const { return events_; }
  /// Per epoch: the first step any pair's command of it acted, and the first step all did.
  const std::map<uint32_t, std::pair<int64_t, int64_t>>& epoch_steps() const { return epochs_; }
  /// What plant.json reports of the loop (at its top level): latency_us (p50, p99, p999, max,
  /// mean, samples), late_latency_us, latency_histogram_us, late, missing, held, stale,
  /// too_old, untimed_commands, command_age_steps_histogram, epochs, events.
  CommandCountsSummary Summary() const;

 private:
  struct Latest {
    int64_t step = -1, sample_step = -1, recv_mono = 0;
    uint32_t epoch = 0;
    double force = 0.0;
  };
  struct StepTimes {
    int64_t step = -1, sample_mono = 0;
  };
  int IndexOf(uint32_t station) const noexcept;

  Options o_;
  std::vector<int> stations_;
  std::vector<Latest> latest_;
  std::vector<char> have_, zeroed_;
  std::vector<StepTimes> times_;  // ring of kSampleHistory steps
  int64_t k_ = -1;
  bool closed_ = false;  // Apply ended step k_
  runtime::LatencyHistogram latency_, late_latency_;
  int64_t late_ = 0, missing_ = 0, held_ = 0, stale_ = 0, too_old_ = 0, untimed_ = 0;
  std::vector<int64_t> age_hist_;
  std::vector<Event> events_;
  std::map<uint32_t, std::pair<int64_t, int64_t>> epochs_;
};

}  // namespace dofc::nodes
