#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <utility>
#include <vector>

#include "runtime/data_listener.hpp"
#include "testbed/pair_controller.hpp"
#include "testbed/pair_endpoints.hpp"
#include "testbed/pair_epochs.hpp"
#include "testbed/sa_node.hpp"
#include "transport/sample.hpp"

namespace dofc::nodes {

/// One S/A pair's life on its endpoints: waits for its gain row (WaitForGainRow), matches its
/// peers and says READY (Start), runs its cycle until the plant is done (Run), and reports
/// (Finish). The step logic (data table, cycle, command law, counters) is PairController's
/// and the epochs' bookkeeping PairEpochs'; here only I/O: what is taken from DDS goes in,
/// what they return goes out. The cycle runs in Cyclone's receive thread (DataListener) and
/// in the node's thread (timers: delayed deliveries, the peer deadline, gain epochs), always
/// under one lock.
class PairLoop {
 public:
  /// @param options, io must outlive the loop.
  PairLoop(const SaNodeOptions& options, PairEndpoints& io);
  ~PairLoop();
  PairLoop(const PairLoop&) = delete;
  PairLoop& operator=(const PairLoop&) = delete;

  /// Says STARTING and waits for the first epoch (transient-local rows: also after a
  /// restart), at most options.gain_timeout_s. The rows wait in their reader until the
  /// plant's status has been seen (at most 10 s), so that a restarted pair judges them
  /// against the running plant's step. Returns false, after saying why on stderr and
  /// publishing FAILED, on a stop request or the timeout.
  bool WaitForGainRow();
  /// Puts the first epoch in force, waits (at most 20 s, then starts anyway, saying so) until
  /// the command writer matched the plant (and the recorder) and the row's peers matched both
  /// ways, and says READY. Precondition: WaitForGainRow returned true.
  void Start();
  /// The cycle until the plant reports DONE or FAILED, or a stop request. Never throws except
  /// std::bad_alloc.
  void Run();
  /// Waits for the recorder's acknowledgements, says DONE with the counts, prints them and
  /// writes sa-<station>.json into options.out_dir (if set). Returns the exit code, 0.
  int Finish();

 private:
  using Clock = std::chrono::steady_clock;

  void TakeStatuses();
  void TakeGains();
  void SetEpochStations();
  void CheckHeard();
  void RunCycle();
  void BeginCycle(int64_t new_cycle);
  void Answer();
  void TakePeers(int64_t now_cycle);
  int64_t WakeTimeoutNs();

  const SaNodeOptions& o_;
  PairEndpoints& io_;
  PairEpochs epochs_;
  PairController pair_;
  bool running_ = false;
  int64_t cycle_ = -1;  // the step being answered; -1: none pending
  int64_t last_cycle_ = -1;
  // The plant's newest step in its (validated) status: the step a pair that (re)starts in a
  // running loop judges activation steps against before its first cycle (else a restart after
  // kMaxActivationLeadSteps would refuse every epoch as implausible).
  int64_t plant_step_ = -1;
  bool done_ = false;  // the plant reported DONE or FAILED
  std::vector<std::pair<dofc_wire_NodeStatus, dds_sample_info_t>> statuses_;
  std::vector<transport::Sample<dofc_wire_GainRow>> rows_;
  // Rows that need a station this pair does not listen to (said when it happens).
  uint64_t unheard_rows_ = 0;
  uint32_t peers_matched_at_start_ = 0;
  std::vector<dofc_wire_SensorSample> own_;
  std::vector<dofc_wire_Measurement> got_;
  int64_t cycle_sample_ns_ = 0;
  Clock::time_point cycle_since_;
  const Clock::duration peer_deadline_;
  uint64_t write_failures_ = 0;
  uint64_t measurement_samples_ = 0;  // taken from DDS: what flowed to this pair
  std::mutex mu_;
  std::vector<std::unique_ptr<runtime::DataListener>> listeners_;
};

}  // namespace dofc::nodes
