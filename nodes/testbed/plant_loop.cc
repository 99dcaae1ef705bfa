#include "testbed/plant_loop.hpp"

#include <fmt/format.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <iostream>
#include <string>
#include <string_view>

#include "design/design_command.hpp"
#include "sim/plant_state_space.hpp"
#include "testbed/node_summaries.hpp"
#include "transport/clock.hpp"
#include "transport/node_names.hpp"
#include "transport/topics.hpp"

namespace dofc::nodes {
namespace {

using Clock = std::chrono::steady_clock;

// Whether a trajectory.csv status stops the run: a full disk, or another write error.
bool StopsRun(TrajectoryStream::Status s) {
  return s == TrajectoryStream::Status::kDiskFull || s == TrajectoryStream::Status::kError;
}

}  // namespace

int PlantOutcome::ExitCode() const {
  return tripped       ? kExitInterlocked
         : disk_full   ? kExitFailure
         : interrupted ? kExitSigint
                       : kExitOk;
}

const char* PlantOutcome::DoneDetail() const {
  return disk_full ? "interrupted: disk full" : interrupted ? "interrupted" : "finished";
}

PlantLoop::PlantLoop(const PlantNodeOptions& o, const RunModel& model, LivePlant& plant,
                     PlantEndpoints& io, std::optional<int> realtime_priority)
    : o_(o),
      model_(model),
      plant_(plant),
      io_(io),
      realtime_priority_(realtime_priority),
      realtime_(model.mode == ClockMode::kRealtime),
      n_(static_cast<Eigen::Index>(model.design.stations.size())),
      steps_(model.steps()),
      collector_({.stations = model.design.stations,
                  .realtime = realtime_,
                  .watchdog_ns = static_cast<int64_t>(o.watchdog_s * 1e9),
                  .max_age_steps = o.max_age_steps}),
      rate_(n_),
      disp_(n_),
      u_(Eigen::VectorXd::Zero(n_)),
      arrived_(static_cast<size_t>(n_), -1),
      traj_({.path = o.out_dir + "/trajectory.csv",
             .modes = plant.modes(),
             .pairs = n_,
             .max_bytes = model.trajectory_max_bytes}),
      modal_x_(static_cast<size_t>(plant.modes())),
      modal_v_(modal_x_.size()),
      force_(static_cast<size_t>(n_)),
      watchdog_ns_(static_cast<int64_t>(o.watchdog_s * 1e9)),
      // Realtime: step 0 is due now, once every node is ready (the start gate: the pairs hold
      // their gains, the coordinator has its contingencies); overruns by o.schedule.
      schedule_(transport::NowMonotonicNs(), static_cast<int64_t>(1.0 / model.rate_hz * 1e9),
                o.deadline_fraction, o.schedule),
      status_every_(std::max<int64_t>(1, std::llround(0.01 * model.rate_hz))),
      // The interlock: commands checked before they act, the state after each step.
      state_(plant, model.design.basis.omega_rad_s, model.safety) {
  got_.reserve(64);
  if (io_.reaction == runtime::DataListener::Reaction::kListener) {
    on_commands_ = std::make_unique<runtime::DataListener>(
        io_.commands.handle(), transport::kCommandTopic, [this]() noexcept {
          std::lock_guard<std::mutex> lock(mu_);
          Deliver(io_.current_step);
          if (collecting_ && collector_.Complete(arrived_)) collected_.notify_one();
        });
  }
}

PlantLoop::~PlantLoop() = default;

void PlantLoop::Run() {
  for (; k_ < steps_ && !StopRequested() && !disk_full_; ++k_) {
    if (!Step(k_)) break;
  }
}

// One step k; false ends the run (a trip, a full disk), leaving k at the step the teardown
// reports (one back when the state of step k - 1 was not finite).
bool PlantLoop::Step(int64_t& k) {
  if (realtime_) SleepUntilMonotonicNs(schedule_.Begin(k, transport::NowMonotonicNs()));
  std::unique_lock<std::mutex> lock(mu_);
  io_.current_step = k;
  plant_.Outputs(rate_, disp_);
  // A state that is not finite is checked before its samples go out.
  if (state_.pending() && !(rate_.allFinite() && disp_.allFinite()) && !state_.Check(k)) {
    return false;
  }
  const int64_t sample_ns = NowRealtimeNs();
  const int64_t sample_mono = transport::NowMonotonicNs();
  // Collect step k. Lockstep waits until every pair not given up on by the watchdog has
  // *sent* its command of step k (the injector may delay or drop it), then applies the
  // newest delivered command of each station. Realtime collects until the step's deadline.
  const int64_t collect_until = realtime_ ? schedule_.Deadline(k) : sample_mono + watchdog_ns_;
  collector_.BeginStep(k, sample_mono);
  WriteSamples(k, sample_ns);
  {
    // While the pairs compute: the part of this step that does not need its commands (for a
    // large chain all of it but the stations' rows, with the modal state of the last step's
    // result in the same pass), so that little is left between the commands and the next
    // step; then the last step's state check (PlantStateCheck: its cost, for the Newmark plant
    // a pass over M_s phi, overlaps the pairs' work instead of adding to the step's).
    lock.unlock();  // the command listener may deliver meanwhile
    plant_.Prepare();
    const bool ok = !state_.pending() || state_.Check(k);
    lock.lock();
    if (!ok) return false;
  }
  Collect(k, collect_until, lock);
  // Stopped while collecting (SIGINT, SIGTERM): step k's commands never act, and the teardown
  // writes state k with the actuators at zero. Applying what had arrived would count the rest
  // as missing (watchdog events for commands nobody failed to send) and step once more.
  if (StopRequested()) return false;
  // Apply: the newest delivered command of each station if young enough (data-age
  // discipline); realtime also requires it within the watchdog; else zero force.
  const size_t events_before = collector_.events().size();
  const uint32_t epoch_k = collector_.Apply(transport::NowMonotonicNs(), arrived_, u_);
  lock.unlock();
  ReportEvents(events_before);
  if (!state_.CheckCommand(k, u_)) {
    // The commands of step k never act: the actuators go to zero and the run stops here.
    u_.setZero();
    PublishState(k, u_);
    AppendRow(k, u_);
    state_.MarkFinalRowWritten();
    return false;
  }
  PublishState(k, u_);
  AppendRow(k, u_);
  if (disk_full_) return false;
  const int c = plant_.Step(u_);
  if (c < 0) {
    ++unconverged_;
  } else {
    clipped_ += c;
  }
  state_.Stepped();  // checked at the next step's start
  // At most every 5 ms of wall time too (a fast lockstep run would otherwise publish one per
  // step).
  if (k % status_every_ == 0 && transport::NowMonotonicNs() - last_status_ns_ >= 5'000'000) {
    PublishProgress(k, epoch_k);
  }
  return true;
}

void PlantLoop::WriteSamples(int64_t k, int64_t sample_ns) {
  for (Eigen::Index i = 0; i < n_; ++i) {
    dofc_wire_SensorSample s{};
    s.station = static_cast<uint32_t>(collector_.station(static_cast<size_t>(i)));
    s.step = k;
    s.source_time_ns = sample_ns;
    s.rate = rate_(i);
    s.displacement = disp_(i);
    if (io_.sensor.Write(s) != DDS_RETCODE_OK) ++write_failures_;
  }
  dds_write_flush(io_.sensor.handle());  // void in Cyclone 0.10: nothing to check
}

// Takes what is there first (a plant running late must still read its commands), then waits
// for the rest until `collect_until`, waking for delayed deliveries too.
void PlantLoop::Collect(int64_t k, int64_t collect_until, std::unique_lock<std::mutex>& lock) {
  collecting_ = true;
  for (bool first = true; !StopRequested(); first = false) {
    if (!first) {
      const int64_t before = transport::NowMonotonicNs();
      if (before >= collect_until) break;
      int64_t wait_ns = std::min<int64_t>(collect_until - before, 10'000'000);
      wait_ns = std::min(wait_ns, std::max<int64_t>(0, io_.commands.NextReleaseNs() - before));
      if (wait_ns > 0) WaitForCommands(lock, before + wait_ns);
    }
    Deliver(k);
    if (collector_.Complete(arrived_)) break;
  }
  collecting_ = false;
}

// Waits until `until_ns` (CLOCK_MONOTONIC) at most, or until woken by data.
void PlantLoop::WaitForCommands(std::unique_lock<std::mutex>& lock, int64_t until_ns) {
  if (on_commands_) {
    collected_.wait_until(lock, Clock::time_point(std::chrono::nanoseconds(until_ns)));
  } else {
    lock.unlock();
    io_.command_wait.Wait(std::chrono::nanoseconds(until_ns - transport::NowMonotonicNs()));
    lock.lock();
  }
}

// Delivered commands go to the collector with the time they were taken. Under mu_.
void PlantLoop::Deliver(int64_t k) {
  io_.commands.Pull(64);
  io_.commands.Release(got_, {k, transport::NowMonotonicNs()});
  const int64_t recv_mono = transport::NowMonotonicNs();
  for (const auto& c : got_) collector_.Deliver(c, recv_mono);
  for (size_t i = 0; i < arrived_.size(); ++i) {
    arrived_[i] = io_.commands.ArrivedStep(static_cast<uint32_t>(collector_.station(i)));
  }
}

void PlantLoop::ReportEvents(size_t from) const {
  for (size_t e = from; e < collector_.events().size(); ++e) {
    const CommandCollector::Event& ev = collector_.events()[e];
    if (std::string_view(ev.what) == "watchdog_zero") {
      std::cerr << fmt::format(
          "dofc plant: watchdog: no command from station {} for step {}; "
          "its actuator goes to zero\n",
          ev.station, ev.step);
    } else {
      std::cerr << fmt::format("dofc plant: station {} commands again at step {}\n", ev.station,
                               ev.step);
    }
  }
}

void PlantLoop::PublishState(int64_t k, const Eigen::VectorXd& f) {
  const Eigen::Index modes = plant_.modes();
  const Eigen::VectorXd& x = state_.x();
  for (Eigen::Index i = 0; i < modes; ++i) {
    modal_x_[static_cast<size_t>(i)] = x(i);
    modal_v_[static_cast<size_t>(i)] = x(modes + i);
  }
  for (Eigen::Index i = 0; i < n_; ++i) force_[static_cast<size_t>(i)] = f(i);
  dofc_wire_PlantState ps{};
  ps.step = k;
  ps.time_s = static_cast<double>(k) / model_.rate_hz;  // as `dofc simulate` writes it
  ps.source_time_ns = NowRealtimeNs();
  ps.energy = state_.energy();
  ps.modal_displacement = {static_cast<uint32_t>(modal_x_.size()),
                           static_cast<uint32_t>(modal_x_.size()), modal_x_.data(), false};
  ps.modal_velocity = {static_cast<uint32_t>(modal_v_.size()),
                       static_cast<uint32_t>(modal_v_.size()), modal_v_.data(), false};
  ps.force = {static_cast<uint32_t>(force_.size()), static_cast<uint32_t>(force_.size()),
              force_.data(), false};
  if (io_.state_writer.Write(ps) != DDS_RETCODE_OK) ++write_failures_;
}

// A full disk stops the run (whole rows kept); a reached cap only ends the file.
void PlantLoop::AppendRow(int64_t k, const Eigen::VectorXd& f) {
  const auto written =
      traj_.Append(k, static_cast<double>(k) / model_.rate_hz, state_.energy(), state_.x(), f);
  disk_full_ = disk_full_ || StopsRun(written);
}

// Live progress for the launcher: latency so far, counts, energy; and, in a secure run, the
// census at most every 250 ms.
void PlantLoop::PublishProgress(int64_t k, uint32_t epoch) {
  last_status_ns_ = transport::NowMonotonicNs();
  dofc_wire_NodeProgress live{};
  {
    std::lock_guard<std::mutex> stats_lock(mu_);
    live.latency_p50_us = collector_.latency().QuantileNs(0.5) / 1e3;
    live.latency_p99_us = collector_.latency().QuantileNs(0.99) / 1e3;
    live.latency_samples = collector_.latency().count();
    live.late = static_cast<uint64_t>(collector_.late());
    live.missing = static_cast<uint64_t>(collector_.missing());
    live.energy = state_.energy();
    live.steps = steps_;
  }
  io_.status.Publish(dofc_wire_NODE_RUNNING, k, epoch, realtime_ ? "realtime" : "lockstep", live);
  if (io_.census && last_status_ns_ - last_census_ns_ >= 250'000'000) {
    last_census_ns_ = last_status_ns_;
    io_.PollCensus();
  }
}

int PlantLoop::Finish() {
  on_commands_.reset();  // no callback runs from here on
  int64_t& k = k_;
  if (state_.pending()) state_.Check(k);  // the loop ended before the last state's check
  io_.PollCensus();
  PlantOutcome outcome;
  outcome.tripped = state_.interlock().tripped();
  outcome.interrupted = !outcome.tripped && k < steps_;
  if (!state_.final_row_written()) {
    PublishState(k, Eigen::VectorXd::Zero(n_));
    AppendRow(k, Eigen::VectorXd::Zero(n_));
  }
  const TrajectoryStream::Status traj_status = traj_.Finish();
  disk_full_ = disk_full_ || StopsRun(traj_status);
  outcome.disk_full = disk_full_;
  if (disk_full_) {
    std::cerr << "dofc plant: error: trajectory.csv: " << traj_.error() << "; run stopped\n";
  } else if (traj_status == TrajectoryStream::Status::kCapped) {
    std::cerr << "dofc plant: trajectory.csv: " << traj_.error() << "; the run went on\n";
  }
  // DONE (below) only once the recorder has every state and sensor sample written.
  io_.state_writer.WaitForAcks(std::chrono::seconds(2));
  io_.sensor.WaitForAcks(std::chrono::seconds(1));
  const sim::Interlock& interlock = state_.interlock();
  if (outcome.tripped) {
    std::cerr << "dofc plant: interlock tripped: " << interlock.trip().Reason()
              << "; actuators zeroed, run stopped\n";
    io_.status.Publish(dofc_wire_NODE_FAILED, k, 0,
                       "interlock: " + interlock.trip().Reason().substr(0, 240));
  } else {
    io_.status.Publish(dofc_wire_NODE_DONE, k, 0, outcome.DoneDetail());
  }
  WriteSummary(o_.out_dir + "/" + transport::SummaryFileName(transport::kPlantNode),
               Summary(outcome, traj_status));
  // Let the DONE status reach everyone before the participant goes away.
  io_.status.Flush(std::chrono::seconds(2));
  return outcome.ExitCode();
}

PlantSummary PlantLoop::Summary(const PlantOutcome& outcome,
                                TrajectoryStream::Status traj_status) const {
  PlantSummary summary;
  summary.mode = realtime_ ? "realtime" : "lockstep";
  summary.rate_hz = model_.rate_hz;
  summary.steps = static_cast<uint64_t>(k_);
  summary.interrupted = outcome.interrupted;
  // "disk full" (ENOSPC, EFBIG, EDQUOT) or another write error of trajectory.csv.
  if (outcome.disk_full) {
    summary.stop_reason = traj_status == TrajectoryStream::Status::kDiskFull
                              ? "disk full"
                              : "trajectory write failed";
  }
  summary.trajectory = traj_.Summary();
  summary.commands = collector_.Summary();
  summary.write_failures = write_failures_ + io_.status.failures();
  const sim::Interlock& interlock = state_.interlock();
  const sim::Trip& trip = interlock.trip();
  const bool tripped = outcome.tripped;
  const auto& stations = model_.design.stations;
  summary.interlock = {.tripped = tripped,
                       .kind = sim::TripKindName(trip.kind),
                       .reason = tripped ? std::optional<std::string>(trip.Reason()) : std::nullopt,
                       .step = tripped ? std::optional<int64_t>(trip.step) : std::nullopt,
                       .pair = tripped && trip.pair >= 0
                                   ? std::optional<int>(stations[static_cast<size_t>(trip.pair)])
                                   : std::nullopt,
                       .initial_energy = interlock.initial_energy(),
                       .max_energy_ratio = model_.safety.max_energy_ratio,
                       .max_force = model_.safety.max_force_n > 0.0
                                        ? std::optional<double>(model_.safety.max_force_n)
                                        : std::nullopt,
                       .action = "actuators zeroed and the run stopped at the trip"};
  summary.saturated = clipped_;
  summary.overruns = schedule_.overruns();
  if (realtime_) {
    summary.schedule =
        ScheduleSummary{.policy = SchedulePolicyName(schedule_.policy()),
                        .overruns = schedule_.overruns(),
                        .after_deadline = schedule_.after_deadline(),
                        .slips = schedule_.slips(),
                        .slipped_ms = static_cast<double>(schedule_.slipped_ns()) / 1e6,
                        .max_behind_ms = static_cast<double>(schedule_.max_behind_ns()) / 1e6};
  }
  summary.unconverged_steps = unconverged_;
  summary.integrator = plant_.integrator();
  summary.plant_threads = plant_.threads();
  summary.helper_share = plant_.helper_share();
  summary.reaction = runtime::DataListener::Name(io_.reaction);
  summary.realtime_priority = realtime_priority_;
  summary.watchdog_s = o_.watchdog_s;
  summary.max_age_steps = o_.max_age_steps;
  summary.injection = io_.injector ? io_.injector->CountersJson() : nlohmann::json();
  summary.dds_sample_lost = io_.commands.reader().SampleLost().total_count;
  summary.command_authority = io_.commands.authority()->Report();
  summary.refused = io_.refusals.Json();
  summary.refused_writers = io_.refusals.WritersJson();
  summary.validation = {.max_force_n = io_.max_force_n,
                        .command_step_window = {.behind = io_.command_check.window().behind,
                                                .ahead = io_.command_check.window().ahead}};
  summary.secure = io_.participant.secure();
  summary.security = io_.census ? io_.census->Report() : nlohmann::json{{"enabled", false}};
  if (io_.census) summary.security["enabled"] = true;
  summary.dds_sample_rejected = io_.commands.reader().SampleRejected().total_count;
  return summary;
}

}  // namespace dofc::nodes
