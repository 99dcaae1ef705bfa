#pragma once

#include <Eigen/Core>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

#include "runtime/data_listener.hpp"
#include "testbed/command_collector.hpp"
#include "testbed/live_plant.hpp"
#include "testbed/plant_endpoints.hpp"
#include "testbed/plant_node.hpp"
#include "testbed/plant_state_check.hpp"
#include "testbed/run_model.hpp"
#include "testbed/step_schedule.hpp"
#include "testbed/trajectory_stream.hpp"

namespace dofc::nodes {

/// How a plant run ended, and what that makes of its exit code and its final status.
struct PlantOutcome {
  bool tripped = false;      ///< The interlock tripped.
  bool disk_full = false;    ///< trajectory.csv could not be written (full disk, other error).
  bool interrupted = false;  ///< Stopped before its last step without a trip.

  /// kExitInterlocked on a trip, else kExitFailure on a full disk, else kExitSigint when
  /// interrupted, else kExitOk.
  int ExitCode() const;
  /// The DONE status's detail (not on a trip: the plant then reports FAILED):
  /// "interrupted: disk full", "interrupted" or "finished".
  const char* DoneDetail() const;
};

/// The plant node's loop, after its start gate: each step publishes the sensor samples, runs
/// the command-independent part of the plant's step and the interlock's check of the last
/// state, collects the pairs' commands (CommandCollector: watchdog, data age, statistics),
/// checks them (interlock), publishes the plant state, appends the trajectory row and steps the
/// plant; about every 10 ms of run time it publishes live progress. Lockstep waits for every
/// pair's command of the step (at most the watchdog); realtime is paced by the wall clock
/// (StepSchedule) and collects until the step's deadline. Commands are taken in Cyclone's
/// receive thread (a DataListener) or in the loop's thread (a waitset), under one lock.
class PlantLoop {
 public:
  /// Opens trajectory.csv in options.out_dir, anchors the realtime schedule at now (step 0 is
  /// due at once) and, with the listener reaction, installs the command listener.
  /// @param plant, io must outlive the loop.
  /// @param realtime_priority the loop thread's SCHED_FIFO priority, if it got one.
  PlantLoop(const PlantNodeOptions& options, const RunModel& model, LivePlant& plant,
            PlantEndpoints& io, std::optional<int> realtime_priority);
  ~PlantLoop();
  PlantLoop(const PlantLoop&) = delete;
  PlantLoop& operator=(const PlantLoop&) = delete;

  /// Runs the steps until the last, a stop request (SIGINT/SIGTERM), an interlock trip or a
  /// trajectory.csv that cannot be written. Returns no status (Finish tells how it ended).
  void Run();

  /// The teardown, once after Run: stops the listener, checks the last state, writes the last
  /// row, closes trajectory.csv, waits for the recorder's acknowledgements, publishes DONE (or
  /// FAILED on a trip), writes plant.json and flushes the status. Returns the exit code
  /// (PlantOutcome::ExitCode). A plant.json that cannot be written is not reported
  /// (WriteSummary).
  int Finish();

 private:
  bool Step(int64_t& k);
  void WriteSamples(int64_t k, int64_t sample_ns);
  void Collect(int64_t k, int64_t collect_until, std::unique_lock<std::mutex>& lock);
  void WaitForCommands(std::unique_lock<std::mutex>& lock, int64_t until_ns);
  void Deliver(int64_t k);
  void ReportEvents(size_t from) const;
  void PublishState(int64_t k, const Eigen::VectorXd& f);
  void AppendRow(int64_t k, const Eigen::VectorXd& f);
  void PublishProgress(int64_t k, uint32_t epoch);
  PlantSummary Summary(const PlantOutcome& outcome, TrajectoryStream::Status traj_status) const;

  const PlantNodeOptions& o_;
  const RunModel& model_;
  LivePlant& plant_;
  PlantEndpoints& io_;
  const std::optional<int> realtime_priority_;
  const bool realtime_;
  const Eigen::Index n_;
  const int64_t steps_;
  CommandCollector collector_;
  Eigen::VectorXd rate_, disp_, u_;
  std::vector<int64_t> arrived_;  // per pair: the newest step whose command arrived
  std::vector<dofc_wire_Command> got_;
  int64_t clipped_ = 0, unconverged_ = 0, last_status_ns_ = 0, last_census_ns_ = 0;
  uint64_t write_failures_ = 0;
  TrajectoryStream traj_;  // trajectory.csv, streamed in blocks as the run goes
  std::vector<double> modal_x_, modal_v_, force_;
  const int64_t watchdog_ns_;
  StepSchedule schedule_;
  // Progress for the launcher (fault schedule) and the coordinator (epoch activation): every
  // status_every_ steps, about every 10 ms of run time.
  const int64_t status_every_;
  PlantStateCheck state_;
  bool disk_full_ = false;  // a full disk stops the run (whole rows kept)
  // Guards the command reader, the collector and arrived_ (the listener runs in Cyclone's
  // receive thread).
  std::mutex mu_;
  std::condition_variable collected_;
  bool collecting_ = false;
  std::unique_ptr<runtime::DataListener> on_commands_;
  int64_t k_ = 0;
};

}  // namespace dofc::nodes
