#include "testbed/plant_node.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <ctime>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "design/design_command.hpp"
#include "runtime/data_listener.hpp"
#include "runtime/realtime_priority.hpp"
#include "sim/interlock.hpp"
#include "testbed/command_collector.hpp"
#include "testbed/node_summaries.hpp"
#include "testbed/run_model.hpp"
#include "testbed/step_schedule.hpp"
#include "testbed/trajectory_stream.hpp"
#include "transport/command_validator.hpp"
#include "transport/injecting_reader.hpp"
#include "transport/node_names.hpp"
#include "transport/participant_census.hpp"
#include "transport/refusal_log.hpp"
#include "transport/status_validator.hpp"
#include "transport/topics.hpp"

namespace dofc::nodes {
namespace {

using Clock = std::chrono::steady_clock;

// Sleeps until an absolute CLOCK_MONOTONIC time [ns].
void SleepUntil(int64_t t_ns) {
  timespec ts{};
  ts.tv_sec = t_ns / 1000000000;
  ts.tv_nsec = t_ns % 1000000000;
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    if (StopRequested()) return;
  }
}

// A sensor writer whose samples go out only on dds_write_flush (or when a packet is full): the
// n samples of a step, written back to back and flushed once, reach each pair in one datagram
// instead of n (n + 1 datagrams per step with the recorder instead of n (n + 1)). Cyclone 0.10
// copies the domain's batching flag into a writer when it is created, and dds_write_set_batch
// sets it for every domain of the process, so it is on around this one creation only (no other
// thread creates writers meanwhile).
transport::Writer<dofc_wire_SensorSample> MakeBatchingSensorWriter(
    transport::Participant& participant) {
  struct Batching {
    Batching() { dds_write_set_batch(true); }
    ~Batching() { dds_write_set_batch(false); }
  } batching;
  return transport::Writer<dofc_wire_SensorSample>(participant);
}

int64_t MonotonicNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

}  // namespace

int RunPlantNode(const PlantNodeOptions& o) {
  InstallStopHandlers();
  const RunModel model =
      LoadRunModel(o.scenario, o.mode, o.rate_hz, o.duration_s, PlantCheck::kKeep);
  std::unique_ptr<LivePlant> plant = model.MakeLivePlant();
  const auto& stations = model.design.stations;
  const auto n = static_cast<Eigen::Index>(stations.size());
  const Eigen::VectorXd& omega = model.design.basis.omega_rad_s;
  const int64_t steps = model.steps();
  const bool realtime = model.mode == ClockMode::kRealtime;
  const double period_s = 1.0 / model.rate_hz;

  std::unique_ptr<transport::FaultInjector> injector = o.join.MakeInjector(transport::kPlantNode);
  transport::Participant participant(o.join.transport(transport::kPlantNode));
  transport::Writer<dofc_wire_SensorSample> sensor = MakeBatchingSensorWriter(participant);
  transport::Writer<dofc_wire_PlantState> state_writer(participant);
  // Realtime: no repair on the critical path (topics.hpp, CycleReliability).
  transport::InjectingReader<dofc_wire_Command> commands(
      participant, injector.get(),
      realtime ? transport::CycleReliability::kBestEffort : transport::CycleReliability::kReliable);
  // A command counts only from its station's partition (with DDS Security: its pair's
  // certificate); tools' station-less commands only in a run without security.
  commands.RequireStationAuthority(participant.partition(), !participant.secure());
  // In a plain run only the run's own pairs count (their writers carry the run's key).
  commands.RequireRunMembership(MembershipKey(participant));
  transport::Reader<dofc_wire_NodeStatus> status_reader(participant);
  StatusPublisher status(participant, transport::kPlantNode);
  // Every command is validated before use (CommandValidator: finite, a pair's station, within
  // the command limit, step in [k - max_age, k], the station's pinned writer); every status
  // comes from its name's pinned writer. Refusals are counted by topic, reason and writer.
  transport::RefusalLog refusals;
  int64_t current_step = -1;  // the plant's step k, the commands' reference
  const double max_force_n = std::max(o.max_force_n, model.saturation_n);
  transport::CommandValidator command_check(
      std::vector<uint32_t>(stations.begin(), stations.end()), max_force_n, o.max_age_steps,
      [reader = commands.handle()](dds_instance_handle_t w) {
        return transport::PublicationMatched(reader, w);
      });
  commands.Validate(
      [&](const dofc_wire_Command& c, dds_instance_handle_t w) {
        return command_check.Check(c, w, current_step);
      },
      &refusals);
  transport::StatusValidator status_check([reader = status_reader.handle()](
                                              dds_instance_handle_t w) {
    return transport::PublicationMatched(reader, w);
  });
  transport::RunMembership status_members =
      transport::RunMembership::ForReader(status_reader.handle(), MembershipKey(participant));
  // With DDS Security: who was on the domain but never matched (refused participants).
  std::unique_ptr<transport::ParticipantCensus> census;
  if (participant.secure()) census = std::make_unique<transport::ParticipantCensus>(participant);
  const std::vector<dds_entity_t> census_readers{commands.handle(), status_reader.handle()};
  const std::vector<dds_entity_t> census_writers{sensor.handle(), state_writer.handle(),
                                                 status.handle()};
  int64_t last_census_ns = 0;
  // Two waitsets: the start gate waits on status, the loop on commands only (a status sample
  // left unread in the loop would keep a shared waitset triggered and spin the plant).
  DataWait wait(participant.handle());
  wait.Attach(status_reader.handle());
  // The commands are taken in Cyclone's receive thread (DataListener, the default), or,
  // DOFC_REACTION=waitset, the loop's thread is woken by a waitset on commands.
  const runtime::DataListener::Reaction reaction = runtime::DataListener::FromEnvironment();
  DataWait command_wait(participant.handle());
  if (reaction == runtime::DataListener::Reaction::kWaitSet) command_wait.Attach(commands.handle());

  // Start gate: every pair and the coordinator ready (they have their gains and matched us).
  std::set<std::string> expected{transport::kCoordinatorNode};
  for (int s : stations) expected.insert(transport::PairNodeName(s));
  if (o.expect_recorder) expected.insert(transport::kRecorderNode);
  std::set<std::string> ready;
  std::map<std::string, std::string> last_detail;  // what a node not yet ready last said
  std::map<std::string, int> pids;
  status.Publish(dofc_wire_NODE_STARTING, 0, 0, "waiting for pairs");
  std::vector<std::pair<dofc_wire_NodeStatus, dds_sample_info_t>> st;
  const auto start_deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                                  std::chrono::duration<double>(o.start_timeout_s));
  while (ready.size() < expected.size()) {
    if (StopRequested() || Clock::now() > start_deadline) {
      std::string missing;
      for (const auto& e : expected) {
        if (ready.count(e)) continue;
        const auto said = last_detail.find(e);
        missing += " " + e +
                   (said == last_detail.end() ? std::string(" (no status seen)")
                                              : " (last said: \"" + said->second + "\")");
      }
      std::cerr << "dofc plant: error: not ready after " << o.start_timeout_s << " s:" << missing
                << '\n';
      status.Publish(dofc_wire_NODE_FAILED, 0, 0, "start timeout");
      status.Flush(std::chrono::seconds(2));  // the coordinator and recorder end on it
      return 1;
    }
    wait.Wait(std::chrono::milliseconds(50));
    status_reader.TakeWithInfo(st, 64);
    for (const auto& [s, info] : st) {
      if (!AcceptStatus(status_check, &status_members, refusals, status_reader.handle(), s, info) ||
          !info.valid_data) {
        continue;
      }
      if (expected.count(s.name)) last_detail[s.name] = s.detail;
      if (s.state == dofc_wire_NODE_READY && expected.count(s.name)) ready.insert(s.name);
      if (s.state == dofc_wire_NODE_FAILED && expected.count(s.name)) {
        std::cerr << "dofc plant: error: " << s.name << " failed: " << s.detail << '\n';
        status.Publish(dofc_wire_NODE_FAILED, 0, 0, std::string(s.name) + " failed");
        status.Flush(std::chrono::seconds(2));
        return 1;
      }
    }
    if (!transport::WaitForMatched(sensor, static_cast<uint32_t>(n), Clock::now())) continue;
  }
  transport::WaitForMatched(commands.reader(), static_cast<uint32_t>(n), start_deadline);
  if (census) census->Poll(census_readers, census_writers);
  status.Publish(dofc_wire_NODE_RUNNING, 0, 0, realtime ? "realtime" : "lockstep");
  std::cerr << fmt::format("dofc plant: running {} steps ({}), {} pairs, reacting in {}\n",
                           steps, realtime ? "realtime" : "lockstep", n,
                           runtime::DataListener::Name(reaction));
  // Opt-in: the loop thread SCHED_FIFO (DOFC_RT_PRIORITY; the receive threads one above).
  const runtime::RealtimePriority rt = runtime::RealtimePriority::FromEnvironment();
  std::string rt_why;
  const bool rt_on = rt.ApplyToThisThread(&rt_why);
  if (rt.priority > 0 && !rt_on) {
    std::cerr << "dofc plant: warning: loop thread not real-time: " << rt_why << '\n';
  }

  // The loop. Step logic (collection, watchdog, data age, statistics) is in CommandCollector;
  // here only I/O and timing.
  CommandCollector collector({.stations = stations,
                              .realtime = realtime,
                              .watchdog_ns = static_cast<int64_t>(o.watchdog_s * 1e9),
                              .max_age_steps = o.max_age_steps});
  Eigen::VectorXd rate(n), disp(n), u = Eigen::VectorXd::Zero(n);
  std::vector<int64_t> arrived(static_cast<size_t>(n), -1);
  std::vector<dofc_wire_Command> got;
  got.reserve(64);
  int64_t clipped = 0, unconverged = 0, last_status_ns = 0;
  uint64_t write_failures = 0;
  // trajectory.csv, streamed in blocks as the run goes (trajectory_stream.hpp).
  const Eigen::Index modes = plant->modes();
  TrajectoryStream traj({.path = o.out_dir + "/trajectory.csv",
                         .modes = modes,
                         .pairs = n,
                         .max_bytes = model.trajectory_max_bytes});
  const Eigen::VectorXd omega_r = omega.head(modes);
  std::vector<double> modal_x(static_cast<size_t>(modes)), modal_v(modal_x.size()),
      force(static_cast<size_t>(n));
  const auto watchdog_ns = static_cast<int64_t>(o.watchdog_s * 1e9);
  const auto period_ns = static_cast<int64_t>(period_s * 1e9);
  // Realtime: step 0 is due now, once every node is ready (the start gate above: the pairs
  // hold their gains, the coordinator has its contingencies); overruns by o.schedule.
  StepSchedule schedule(MonotonicNs(), period_ns, o.deadline_fraction, o.schedule);
  // Progress for the launcher (fault schedule) and the coordinator (epoch activation): about
  // every 10 ms of run time.
  const int64_t status_every = std::max<int64_t>(1, std::llround(0.01 * model.rate_hz));

  Eigen::VectorXd x = plant->ModalState(), next = x;
  double energy = sim::ModalEnergy(omega_r, x);
  // The interlock: commands checked before they act, the state after each step.
  sim::Interlock interlock(model.safety, energy);
  bool final_row_written = false;
  auto publish_state = [&](int64_t k, const Eigen::VectorXd& f) {
    for (Eigen::Index i = 0; i < modes; ++i) {
      modal_x[static_cast<size_t>(i)] = x(i);
      modal_v[static_cast<size_t>(i)] = x(modes + i);
    }
    for (Eigen::Index i = 0; i < n; ++i) force[static_cast<size_t>(i)] = f(i);
    dofc_wire_PlantState ps{};
    ps.step = k;
    ps.time_s = static_cast<double>(k) / model.rate_hz;  // as `dofc simulate` writes it
    ps.source_time_ns = NowRealtimeNs();
    ps.energy = energy;
    ps.modal_displacement = {static_cast<uint32_t>(modal_x.size()),
                             static_cast<uint32_t>(modal_x.size()), modal_x.data(), false};
    ps.modal_velocity = {static_cast<uint32_t>(modal_v.size()),
                         static_cast<uint32_t>(modal_v.size()), modal_v.data(), false};
    ps.force = {static_cast<uint32_t>(force.size()), static_cast<uint32_t>(force.size()),
                force.data(), false};
    if (state_writer.Write(ps) != DDS_RETCODE_OK) ++write_failures;
  };
  // A full disk stops the run (whole rows kept); a reached cap only ends the file.
  bool disk_full = false;
  auto append_row = [&](int64_t k, const Eigen::VectorXd& f) {
    const auto written =
        traj.Append(k, static_cast<double>(k) / model.rate_hz, sim::ModalEnergy(omega_r, x), x, f);
    disk_full = disk_full || written == TrajectoryStream::Status::kDiskFull ||
                written == TrajectoryStream::Status::kError;
  };
  auto station_of = [&](size_t i) { return static_cast<uint32_t>(stations[i]); };
  // Delivered commands go to the collector with the time they were taken. `mu` guards the
  // reader, the collector and `arrived` (the listener runs in Cyclone's receive thread).
  std::mutex mu;
  std::condition_variable collected;
  bool collecting = false;
  auto deliver = [&](int64_t k) {
    commands.Pull(64);
    commands.Release(got, {k, MonotonicNs()});
    const int64_t recv_mono = MonotonicNs();
    for (const auto& c : got) collector.Deliver(c, recv_mono);
    for (size_t i = 0; i < arrived.size(); ++i) arrived[i] = commands.ArrivedStep(station_of(i));
  };
  std::unique_ptr<runtime::DataListener> on_commands;
  if (reaction == runtime::DataListener::Reaction::kListener) {
    on_commands = std::make_unique<runtime::DataListener>(
        commands.handle(), transport::kCommandTopic, [&]() noexcept {
          std::lock_guard<std::mutex> lock(mu);
          deliver(current_step);
          if (collecting && collector.Complete(arrived)) collected.notify_one();
        });
  }
  // Waits until `until_ns` (CLOCK_MONOTONIC) at most, or until woken by data.
  auto wait_for_commands = [&](std::unique_lock<std::mutex>& lock, int64_t until_ns) {
    if (on_commands) {
      collected.wait_until(lock, Clock::time_point(std::chrono::nanoseconds(until_ns)));
    } else {
      lock.unlock();
      command_wait.Wait(std::chrono::nanoseconds(until_ns - MonotonicNs()));
      lock.lock();
    }
  };

  // The interlock's check of the state the last step produced (step `at`), with its modal state
  // and energy. It runs at the start of the next step's command window, once that step's
  // sensor samples are out, so that its cost (for the Newmark plant a pass over M_s phi, 0.38
  // ms at 100,000 DOF) overlaps the pairs' work instead of adding to the step's; a state that
  // is not finite is checked before its samples go out. Returns false on a trip, leaving x,
  // energy, `at` and final_row_written as a check at the end of the step would have.
  bool state_pending = false;
  auto check_state = [&](int64_t& at) {
    state_pending = false;
    plant->ModalStateInto(next);
    const double next_energy = sim::ModalEnergy(omega_r, next);
    if (!interlock.CheckState(at, next, next_energy)) {
      if (interlock.trip().kind == sim::TripKind::kEnergy) {
        // A finite state over the limit: it is the last row (with zero force).
        x.swap(next);
        energy = next_energy;
      } else {
        final_row_written = true;  // the last finite state is row at - 1, already written
        --at;
      }
      return false;
    }
    x.swap(next);
    energy = next_energy;
    return true;
  };

  int64_t k = 0;
  for (; k < steps && !StopRequested() && !disk_full; ++k) {
    if (realtime) SleepUntil(schedule.Begin(k, MonotonicNs()));
    std::unique_lock<std::mutex> lock(mu);
    current_step = k;
    plant->Outputs(rate, disp);
    if (state_pending && !(rate.allFinite() && disp.allFinite()) && !check_state(k)) break;
    const int64_t sample_ns = NowRealtimeNs();
    const int64_t sample_mono = MonotonicNs();
    // Collect step k. Lockstep waits until every pair not given up on by the watchdog has
    // *sent* its command of step k (the injector may delay or drop it), then applies the
    // newest delivered command of each station. Realtime collects until the step's deadline.
    const int64_t collect_until = realtime ? schedule.Deadline(k) : sample_mono + watchdog_ns;
    collector.BeginStep(k, sample_mono);
    for (Eigen::Index i = 0; i < n; ++i) {
      dofc_wire_SensorSample s{};
      s.station = station_of(static_cast<size_t>(i));
      s.step = k;
      s.source_time_ns = sample_ns;
      s.rate = rate(i);
      s.displacement = disp(i);
      if (sensor.Write(s) != DDS_RETCODE_OK) ++write_failures;
    }
    dds_write_flush(sensor.handle());  // void in Cyclone 0.10: nothing to check
    {
      // While the pairs compute: the part of this step that does not need its commands (for a
      // large chain all of it but the stations' rows, with the modal state of the last step's
      // result in the same pass), so that little is left between the commands and the next
      // step; then the last step's state check.
      lock.unlock();  // the command listener may deliver meanwhile
      plant->Prepare();
      const bool ok = !state_pending || check_state(k);
      lock.lock();
      if (!ok) break;
    }
    // Take what is there first (a plant running late must still read its commands), then
    // wait for the rest until the deadline.
    collecting = true;
    for (bool first = true; !StopRequested(); first = false) {
      if (!first) {
        const int64_t before = MonotonicNs();
        if (before >= collect_until) break;
        int64_t wait_ns = std::min<int64_t>(collect_until - before, 10'000'000);
        wait_ns = std::min(wait_ns, std::max<int64_t>(0, commands.NextReleaseNs() - before));
        if (wait_ns > 0) wait_for_commands(lock, before + wait_ns);
      }
      deliver(k);
      if (collector.Complete(arrived)) break;
    }
    collecting = false;
    // Apply: the newest delivered command of each station if young enough (data-age
    // discipline); realtime also requires it within the watchdog; else zero force.
    const size_t events_before = collector.events().size();
    const uint32_t epoch_k = collector.Apply(MonotonicNs(), arrived, u);
    lock.unlock();
    for (size_t e = events_before; e < collector.events().size(); ++e) {
      const CommandCollector::Event& ev = collector.events()[e];
      if (std::string_view(ev.what) == "watchdog_zero") {
        std::cerr << fmt::format("dofc plant: watchdog: no command from station {} for step {}; "
                                 "its actuator goes to zero\n",
                                 ev.station, ev.step);
      } else {
        std::cerr << fmt::format("dofc plant: station {} commands again at step {}\n",
                                 ev.station, ev.step);
      }
    }
    if (!interlock.CheckCommand(k, u)) {
      // The commands of step k never act: the actuators go to zero and the run stops here.
      u.setZero();
      publish_state(k, u);
      append_row(k, u);
      final_row_written = true;
      break;
    }
    publish_state(k, u);
    append_row(k, u);
    if (disk_full) break;
    const int c = plant->Step(u);
    if (c < 0) {
      ++unconverged;
    } else {
      clipped += c;
    }
    state_pending = true;  // checked at the next step's start (check_state)
    // At most every 5 ms of wall time too (a fast lockstep run would otherwise publish one per
    // step).
    if (k % status_every == 0 && MonotonicNs() - last_status_ns >= 5'000'000) {
      last_status_ns = MonotonicNs();
      // Live progress for the launcher: latency so far, counts, energy.
      dofc_wire_NodeProgress live{};
      {
        std::lock_guard<std::mutex> stats_lock(mu);
        live.latency_p50_us = collector.latency().QuantileNs(0.5) / 1e3;
        live.latency_p99_us = collector.latency().QuantileNs(0.99) / 1e3;
        live.latency_samples = collector.latency().count();
        live.late = static_cast<uint64_t>(collector.late());
        live.missing = static_cast<uint64_t>(collector.missing());
        live.energy = energy;
        live.steps = steps;
      }
      status.Publish(dofc_wire_NODE_RUNNING, k, epoch_k, realtime ? "realtime" : "lockstep", live);
      if (census && last_status_ns - last_census_ns >= 250'000'000) {
        last_census_ns = last_status_ns;
        census->Poll(census_readers, census_writers);
      }
    }
  }
  on_commands.reset();  // no callback runs from here on
  if (state_pending) check_state(k);  // the loop ended before the last state's check
  if (census) census->Poll(census_readers, census_writers);
  const bool tripped = interlock.tripped();
  const bool interrupted = !tripped && k < steps;
  if (!final_row_written) {
    publish_state(k, Eigen::VectorXd::Zero(n));
    append_row(k, Eigen::VectorXd::Zero(n));
  }
  const TrajectoryStream::Status traj_status = traj.Finish();
  disk_full = disk_full || traj_status == TrajectoryStream::Status::kDiskFull ||
              traj_status == TrajectoryStream::Status::kError;
  if (disk_full) {
    std::cerr << "dofc plant: error: trajectory.csv: " << traj.error() << "; run stopped\n";
  } else if (traj_status == TrajectoryStream::Status::kCapped) {
    std::cerr << "dofc plant: trajectory.csv: " << traj.error() << "; the run went on\n";
  }
  // DONE (below) only once the recorder has every state and sensor sample written.
  state_writer.WaitForAcks(std::chrono::seconds(2));
  sensor.WaitForAcks(std::chrono::seconds(1));
  if (tripped) {
    std::cerr << "dofc plant: interlock tripped: " << interlock.trip().Reason()
              << "; actuators zeroed, run stopped\n";
    status.Publish(dofc_wire_NODE_FAILED, k, 0,
                   "interlock: " + interlock.trip().Reason().substr(0, 240));
  } else {
    status.Publish(dofc_wire_NODE_DONE, k, 0,
                   disk_full     ? "interrupted: disk full"
                   : interrupted ? "interrupted"
                                 : "finished");
  }

  PlantSummary summary;
  summary.mode = realtime ? "realtime" : "lockstep";
  summary.rate_hz = model.rate_hz;
  summary.steps = static_cast<uint64_t>(k);
  summary.interrupted = interrupted;
  // "disk full" (ENOSPC, EFBIG, EDQUOT) or another write error of trajectory.csv.
  if (disk_full) {
    summary.stop_reason = traj_status == TrajectoryStream::Status::kDiskFull
                              ? "disk full"
                              : "trajectory write failed";
  }
  summary.trajectory = traj.Summary();
  summary.commands = collector.Summary();
  summary.write_failures = write_failures + status.failures();
  const sim::Trip& trip = interlock.trip();
  summary.interlock = {.tripped = tripped,
                       .kind = sim::TripKindName(trip.kind),
                       .reason = tripped ? std::optional<std::string>(trip.Reason()) : std::nullopt,
                       .step = tripped ? std::optional<int64_t>(trip.step) : std::nullopt,
                       .pair = tripped && trip.pair >= 0
                                   ? std::optional<int>(stations[static_cast<size_t>(trip.pair)])
                                   : std::nullopt,
                       .initial_energy = interlock.initial_energy(),
                       .max_energy_ratio = model.safety.max_energy_ratio,
                       .max_force = model.safety.max_force_n > 0.0
                                        ? std::optional<double>(model.safety.max_force_n)
                                        : std::nullopt,
                       .action = "actuators zeroed and the run stopped at the trip"};
  summary.saturated = clipped;
  summary.overruns = schedule.overruns();
  if (realtime) {
    summary.schedule =
        ScheduleSummary{.policy = SchedulePolicyName(schedule.policy()),
                        .overruns = schedule.overruns(),
                        .after_deadline = schedule.after_deadline(),
                        .slips = schedule.slips(),
                        .slipped_ms = static_cast<double>(schedule.slipped_ns()) / 1e6,
                        .max_behind_ms = static_cast<double>(schedule.max_behind_ns()) / 1e6};
  }
  summary.unconverged_steps = unconverged;
  summary.integrator = plant->integrator();
  summary.plant_threads = plant->threads();
  summary.helper_share = plant->helper_share();
  summary.reaction = runtime::DataListener::Name(reaction);
  if (rt_on) summary.realtime_priority = rt.priority;
  summary.watchdog_s = o.watchdog_s;
  summary.max_age_steps = o.max_age_steps;
  summary.injection = injector ? injector->CountersJson() : nlohmann::json();
  summary.dds_sample_lost = commands.reader().SampleLost().total_count;
  summary.command_authority = commands.authority()->Report();
  summary.refused = refusals.Json();
  summary.refused_writers = refusals.WritersJson();
  summary.validation = {.max_force_n = max_force_n,
                        .command_step_window = {.behind = command_check.window().behind,
                                                .ahead = command_check.window().ahead}};
  summary.secure = participant.secure();
  summary.security = census ? census->Report() : nlohmann::json{{"enabled", false}};
  if (census) summary.security["enabled"] = true;
  summary.dds_sample_rejected = commands.reader().SampleRejected().total_count;
  WriteSummary(o.out_dir + "/" + transport::SummaryFileName(transport::kPlantNode), summary);
  // Let the DONE status reach everyone before the participant goes away.
  status.Flush(std::chrono::seconds(2));
  return tripped       ? kExitInterlocked
         : disk_full   ? kExitFailure
         : interrupted ? kExitSigint
                       : kExitOk;
}

}  // namespace dofc::nodes
