#include "testbed/sa_node.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <charconv>
#include <fstream>
#include <iostream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>
#include <vector>

#include "model/input_error.hpp"
#include "runtime/data_listener.hpp"
#include "testbed/gain_epoch_validator.hpp"
#include "testbed/node_summaries.hpp"
#include "testbed/pair_controller.hpp"
#include "transport/injecting_reader.hpp"
#include "transport/measurement_validator.hpp"
#include "transport/node_names.hpp"
#include "transport/refusal_log.hpp"
#include "transport/sensor_validator.hpp"
#include "transport/status_validator.hpp"
#include "transport/topics.hpp"

namespace dofc::nodes {
namespace {

using Clock = std::chrono::steady_clock;

using Row = GainEpochValidator::Row;

// Whether this thread holds the pair's cycle lock. Cyclone delivers the pair's own measurement
// to its own peers reader from inside the write, in the writing thread, which holds the lock:
// the listener skips that re-entry (a pair ignores its own measurement; the sample is taken
// with the next pull).
thread_local bool in_cycle = false;

class CycleLock {
 public:
  explicit CycleLock(std::mutex& mu) : lock_(mu) { in_cycle = true; }
  ~CycleLock() { in_cycle = false; }
  CycleLock(const CycleLock&) = delete;
  CycleLock& operator=(const CycleLock&) = delete;

 private:
  std::lock_guard<std::mutex> lock_;
};

// Where the peers reader subscribes: the listened stations' partitions; a pair that listens to
// nobody subscribes to a partition no pair publishes in; nullopt: every station's (pattern).
std::vector<std::string> PeerPartitions(const std::string& run,
                                        const std::optional<std::vector<int>>& listen_to) {
  if (!listen_to) return {};
  if (listen_to->empty()) return {transport::NoStationPartition(run)};
  std::vector<std::string> p;
  for (int j : *listen_to) p.push_back(transport::StationPartition(run, j));
  return p;
}

}  // namespace

std::optional<std::vector<int>> ParseListenTo(const std::string& text, int own_station) {
  if (text == "all") return std::nullopt;
  std::vector<int> st;
  if (text == "none") return st;
  auto fail = [&](const std::string& item, const std::string& why) {
    throw model::InputError(fmt::format(
        "dofc sa --listen-to '{}': {}: got '{}', expected 'all', 'none' or comma-separated "
        "station numbers of the other pairs (e.g. 3,9)",
        text, why, item));
  };
  size_t at = 0;
  while (at <= text.size()) {
    const size_t comma = std::min(text.find(',', at), text.size());
    const std::string item = text.substr(at, comma - at);
    int v = 0;
    const auto [end, ec] = std::from_chars(item.data(), item.data() + item.size(), v);
    if (item.empty() || ec != std::errc() || end != item.data() + item.size() || v < 1) {
      fail(item, "not a station number");
    }
    if (v == own_station) fail(item, "a pair does not listen to its own station");
    if (std::find(st.begin(), st.end(), v) != st.end()) fail(item, "listed twice");
    st.push_back(v);
    at = comma + 1;
  }
  std::sort(st.begin(), st.end());
  return st;
}

int RunSaNode(const SaNodeOptions& o) {
  InstallStopHandlers();
  const std::string name = transport::PairNodeName(o.station);
  const auto me = static_cast<uint32_t>(o.station);
  std::unique_ptr<transport::FaultInjector> injector = o.join.MakeInjector(name);
  transport::Participant participant(o.join.transport(name));
  // Realtime: no repair on the critical path (topics.hpp, CycleReliability).
  const transport::CycleReliability reliability = o.lockstep
                                                      ? transport::CycleReliability::kReliable
                                                      : transport::CycleReliability::kBestEffort;
  transport::InjectingReader<dofc_wire_SensorSample> sensors(participant, injector.get(),
                                                             reliability);
  sensors.OnlyStation(me);
  // In a plain run only the run's own nodes count (their writers carry the run's key): an
  // intruder first on the sensor link is refused, never pinned.
  sensors.RequireRunMembership(MembershipKey(participant));
  // Only the listened stations' measurements reach this pair (their partitions), and each
  // counts only from its station's partition (with DDS Security: its pair's certificate).
  transport::InjectingReader<dofc_wire_Measurement> peers(
      participant, injector.get(), reliability,
      PeerPartitions(participant.partition(), o.listen_to));
  // Tools' station-less measurements (bag play, in the station-any partition, which only a
  // pair listening to every station subscribes to) count only in a run without security.
  peers.RequireStationAuthority(participant.partition(), !participant.secure());
  peers.RequireRunMembership(MembershipKey(participant));
  transport::Reader<dofc_wire_GainRow> gains(participant);
  transport::Reader<dofc_wire_NodeStatus> status_reader(participant);
  transport::Writer<dofc_wire_Measurement> measurement(
      participant, transport::StationPartition(participant.partition(), o.station));
  transport::Writer<dofc_wire_Command> command(
      participant, transport::StationPartition(participant.partition(), o.station));
  StatusPublisher status(participant, name);
  // Every sample is validated before use; refusals are counted by topic, reason and writer.
  transport::RefusalLog refusals;
  auto matched_by = [](dds_entity_t reader) {
    return [reader](dds_instance_handle_t w) { return transport::PublicationMatched(reader, w); };
  };
  transport::SensorValidator sensor_check(me, o.max_age_steps, o.lockstep,
                                          matched_by(sensors.handle()));
  sensors.Validate([&](const dofc_wire_SensorSample& s,
                       dds_instance_handle_t w) { return sensor_check.Check(s, w); },
                   &refusals);
  transport::MeasurementValidator peer_check(o.max_age_steps, matched_by(peers.handle()));
  // The receiver's step for peers' data: the newest plant step that arrived on the own link.
  peers.Validate(
      [&](const dofc_wire_Measurement& m, dds_instance_handle_t w) {
        return peer_check.Check(m, w, sensors.ArrivedStep(me));
      },
      &refusals);
  GainEpochValidator gain_check(me, matched_by(gains.handle()));
  transport::StatusValidator status_check(matched_by(status_reader.handle()));
  transport::RunMembership gain_members =
      transport::RunMembership::ForReader(gains.handle(), MembershipKey(participant));
  transport::RunMembership status_members =
      transport::RunMembership::ForReader(status_reader.handle(), MembershipKey(participant));
  // The cycle runs in Cyclone's receive thread (DataListener, below; the default), or,
  // DOFC_REACTION=waitset, in this thread, woken by a waitset on sensor samples and peers'
  // measurements.
  const runtime::DataListener::Reaction reaction = runtime::DataListener::FromEnvironment();
  DataWait wait(participant.handle());
  for (dds_entity_t r : {gains.handle(), status_reader.handle()}) wait.Attach(r);
  if (reaction == runtime::DataListener::Reaction::kWaitSet) {
    wait.Attach(sensors.handle());
    wait.Attach(peers.handle());
  }
  status.Publish(dofc_wire_NODE_STARTING, 0, 0, "waiting for gain row");

  // The gain row (transient-local: also after a restart). An empty row means: this station
  // is not part of the epoch (degraded mode after its failure); the pair then stays silent.
  // Every row of every epoch is checked (GainEpochValidator) and an epoch is taken only when
  // all its rows are there and its C1, C2 are symmetric PSD; a refused epoch leaves the one
  // in force, and the status says so.
  Row row, next;
  bool have_next = false;
  bool running = false;
  int64_t cycle = -1;  // the step being answered; -1: none pending
  int64_t last_cycle = -1;
  uint32_t last_refused_epoch = 0;
  // The plant's newest step in its (validated) status: the step a pair that (re)starts in a
  // running loop judges activation steps against before its first cycle (else a restart after
  // kMaxActivationLeadSteps would refuse every epoch as implausible).
  int64_t plant_step = -1;
  std::vector<std::pair<dofc_wire_NodeStatus, dds_sample_info_t>> st;
  bool done = false;
  auto take_statuses = [&] {
    status_reader.TakeWithInfo(st, 16);
    for (const auto& [s, info] : st) {
      if (!AcceptStatus(status_check, &status_members, refusals, status_reader.handle(), s, info) ||
          !info.valid_data || std::string(s.name) != transport::kPlantNode) {
        continue;
      }
      plant_step = std::max(plant_step, s.step);
      if (s.state == dofc_wire_NODE_DONE || s.state == dofc_wire_NODE_FAILED) done = true;
    }
  };
  std::vector<transport::Sample<dofc_wire_GainRow>> rows;
  auto epoch_stations = [&] {
    peer_check.SetEpochStations(row.epoch_stations,
                                have_next ? next.epoch_stations : std::vector<uint32_t>{});
  };
  auto take_gains = [&] {
    gains.Take(rows, 16);
    const int64_t k = std::max({cycle, last_cycle, plant_step});
    for (const auto& g : rows) {
      const dds_instance_handle_t w = g.info().publication_handle;
      transport::RefusalReason why = gain_members.Check(w);
      if (why == transport::RefusalReason::kAccepted) {
        why = gain_check.Offer(g.value(), w, k, row.epoch);
      }
      if (why == transport::RefusalReason::kAccepted) continue;
      refusals.Count(transport::kGainTopic, why, gains.handle(), w);
      if (g.value().epoch != last_refused_epoch) {
        last_refused_epoch = g.value().epoch;
        const std::string what =
            fmt::format("refused gain epoch {} (row of station {}: {}); keeping epoch {}",
                        g.value().epoch, g.value().station, transport::ReasonName(why), row.epoch);
        std::cerr << fmt::format("dofc sa: {}: {}\n", name, what);
        status.Publish(running ? dofc_wire_NODE_RUNNING : dofc_wire_NODE_STARTING, k, row.epoch,
                       what);
      }
    }
    if (std::optional<Row> r = gain_check.TakeReady(row.epoch)) {
      if (!have_next || r->epoch > next.epoch) {
        next = std::move(*r);
        have_next = true;
        epoch_stations();
      }
    }
  };
  const auto gain_deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                                std::chrono::duration<double>(o.gain_timeout_s));
  constexpr auto kPlantStatusGrace = std::chrono::seconds(10);
  const auto status_grace = Clock::now() + kPlantStatusGrace;
  while (!have_next) {
    if (StopRequested() || Clock::now() > gain_deadline) {
      std::cerr << "dofc sa: error: " << name << ": no gain row for station " << o.station
                << " after " << o.gain_timeout_s << " s\n";
      status.Publish(dofc_wire_NODE_FAILED, 0, 0, "no gain row");
      return 1;
    }
    wait.Wait(std::chrono::milliseconds(50));
    take_statuses();
    // Rows are judged against the plant's step: a restarted pair whose (transient-local) rows
    // arrive before the plant's status would judge them against step -1 and refuse a late
    // epoch as implausible for good, since the rows never come again. So the rows wait in the
    // reader until the plant's status is there, at most kPlantStatusGrace.
    if (plant_step >= 0 || Clock::now() > status_grace) {
      take_gains();
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));  // the rows stay unread
    }
  }
  row = next;
  have_next = false;
  epoch_stations();
  // Before saying READY (the plant starts on it): the peers of the row matched both ways, so
  // their measurements of step 0 are not lost to discovery still in progress; with a recorder,
  // its readers too (the recorder's READY says it matched this pair's writers, not that they
  // matched it).
  const uint32_t recorder_n = o.expect_recorder ? 1 : 0;
  const auto match_deadline = Clock::now() + std::chrono::seconds(20);
  if (!transport::WaitForMatched(command, 1 + recorder_n, match_deadline)) {
    std::cerr << fmt::format(
        "dofc sa: {}: the command writer matched {} of {} readers (plant{}) "
        "after 20 s; starting anyway\n",
        name, command.Matched(), 1 + recorder_n, recorder_n ? ", recorder" : "");
  }
  if (!row.stations.empty()) {
    // Symmetric graphs: the pairs this one listens to listen to it.
    const auto peers_n =
        static_cast<uint32_t>(o.listen_to ? o.listen_to->size() : row.stations.size() - 1);
    if (!transport::WaitForMatched(measurement, peers_n + recorder_n, match_deadline) ||
        !transport::WaitForMatched(peers.reader(), peers_n, match_deadline)) {
      std::cerr << fmt::format(
          "dofc sa: {}: only {} of {} peers matched after 20 s; "
          "starting anyway\n",
          name, peers.reader().Matched(), peers_n);
    }
  }
  status.Publish(dofc_wire_NODE_READY, 0, row.epoch,
                 row.stations.empty() ? "inactive in this epoch" : "gain row received");
  running = true;
  std::cerr << fmt::format("dofc sa: {}: epoch {} ({} terms)\n", name, row.epoch,
                           row.stations.size());

  // The step logic (data table, cycle, command law, counters) is in PairController; here
  // only I/O: what is taken from DDS goes in, what it returns goes out.
  PairController pair(me, o.max_age_steps, o.lockstep);
  // Peers a row needs that this pair does not listen to: their terms can only be held or left
  // out. Never the case for the launcher's rows (same graph); said when it happens.
  uint64_t unheard_rows = 0;
  auto check_heard = [&] {
    if (!o.listen_to) return;
    std::vector<uint32_t> unheard;
    for (uint32_t j : pair.NeededPeers()) {
      if (!std::binary_search(o.listen_to->begin(), o.listen_to->end(), static_cast<int>(j))) {
        unheard.push_back(j);
      }
    }
    if (unheard.empty()) return;
    ++unheard_rows;
    std::cerr << fmt::format(
        "dofc sa: {}: error: epoch {} needs stations {} that this pair does "
        "not listen to (--listen-to {}); their terms will be left out\n",
        name, row.epoch, fmt::join(unheard, ","), fmt::join(*o.listen_to, ","));
  };
  pair.SetRow(row);
  check_heard();
  const uint32_t peers_matched_at_start = peers.reader().Matched();
  std::vector<dofc_wire_SensorSample> own;
  std::vector<dofc_wire_Measurement> got;
  own.reserve(16);
  got.reserve(64);
  int64_t cycle_sample_ns = 0;
  auto cycle_since = Clock::now();
  const auto peer_deadline =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.peer_deadline_s));
  uint64_t write_failures = 0;

  auto answer = [&] {
    dofc_wire_Command c = pair.Answer();
    c.source_time_ns = NowRealtimeNs();
    c.sample_time_ns = cycle_sample_ns;
    if (command.Write(c) != DDS_RETCODE_OK) ++write_failures;
  };
  uint64_t measurement_samples = 0;  // taken from DDS: what flowed to this pair
  auto take_peers = [&](int64_t now_cycle) {
    measurement_samples += peers.Pull(64);
    peers.Release(got, {now_cycle, transport::NowMonotonicNs()});
    for (const auto& m : got) pair.PeerMeasurement(m);
  };
  auto arrived = [&](uint32_t j) { return peers.ArrivedStep(j); };

  // One pass of the cycle: deliveries in, measurement and command out. Runs in the listener
  // (receive thread) and in this thread (timers: delayed deliveries, the peer deadline, gain
  // epochs), always under `mu`.
  std::mutex mu;
  auto run_cycle = [&] {
    sensors.Pull(16);
    // A new cycle: lockstep, the plant's step k arrived (the sample itself may be delayed or
    // dropped); realtime, a sample was delivered.
    const int64_t arrived_own = sensors.ArrivedStep(me);
    const transport::InjectingReader<dofc_wire_SensorSample>::Now now{arrived_own,
                                                                      transport::NowMonotonicNs()};
    sensors.Release(own, now);
    int64_t new_cycle = -1;
    for (const auto& s : own) {
      pair.OwnSample(s.step, s.rate, s.displacement);
      cycle_sample_ns = s.source_time_ns;
      if (!o.lockstep) new_cycle = std::max(new_cycle, s.step);
    }
    if (o.lockstep) new_cycle = arrived_own;
    if (pair.IsNewCycle(new_cycle)) {
      if (pair.pending() && pair.active()) answer();  // superseded: answer with what we have
      pair.BeginCycle(new_cycle);
      cycle_since = Clock::now();
      // A new epoch takes effect at its activation step, for every pair alike.
      if (have_next && new_cycle >= next.activation_step) {
        row = next;
        have_next = false;
        pair.SetRow(row);
        check_heard();
        epoch_stations();
        std::cerr << fmt::format("dofc sa: {}: epoch {} from step {} ({} terms)\n", name, row.epoch,
                                 new_cycle, row.stations.size());
        status.Publish(dofc_wire_NODE_RUNNING, new_cycle, row.epoch,
                       row.stations.empty() ? "inactive in this epoch" : "epoch switched");
      }
      dofc_wire_Measurement m = pair.Measurement();
      m.source_time_ns = NowRealtimeNs();
      m.sample_time_ns = cycle_sample_ns;
      // A pair not part of the epoch publishes nothing: its peers would refuse it.
      if (pair.active() && measurement.Write(m) != DDS_RETCODE_OK) ++write_failures;
    }
    take_peers(pair.pending() ? pair.cycle() : pair.last_cycle());
    if (pair.pending()) {
      if (pair.PeersComplete(arrived)) {
        if (o.lockstep) take_peers(pair.cycle());
        answer();
      } else if (Clock::now() - cycle_since > peer_deadline) {
        answer();
      }
    }
    cycle = pair.cycle();
    last_cycle = pair.last_cycle();
  };
  std::vector<std::unique_ptr<runtime::DataListener>> listeners;
  if (reaction == runtime::DataListener::Reaction::kListener) {
    auto react = [&]() noexcept {
      if (in_cycle) return;  // re-entered by the local delivery of our own write
      CycleLock lock(mu);
      run_cycle();
    };
    listeners.push_back(
        std::make_unique<runtime::DataListener>(sensors.handle(), transport::kSensorTopic, react));
    listeners.push_back(std::make_unique<runtime::DataListener>(
        peers.handle(), transport::kMeasurementTopic, react));
  }

  while (!StopRequested() && !done) {
    // Wake for the next delayed delivery and the peer deadline as well as for DDS data.
    int64_t timeout_ns = 20'000'000;
    {
      std::lock_guard<std::mutex> lock(mu);
      const int64_t now_ns = transport::NowMonotonicNs();
      timeout_ns =
          std::min(timeout_ns, std::min(sensors.NextReleaseNs(), peers.NextReleaseNs()) - now_ns);
      if (pair.pending()) {
        timeout_ns =
            std::min<int64_t>(timeout_ns, std::chrono::duration_cast<std::chrono::nanoseconds>(
                                              cycle_since + peer_deadline - Clock::now())
                                                  .count() +
                                              1000);
      }
    }
    if (timeout_ns > 0) wait.Wait(std::chrono::nanoseconds(timeout_ns));
    {
      CycleLock lock(mu);
      take_gains();
      run_cycle();
    }
    take_statuses();
  }
  listeners.clear();  // no callback runs from here on
  // DONE only once every reliable reader (the recorder) has what this pair wrote: the recorder
  // stops when every node is DONE, and must not stop before the last command reached it.
  command.WaitForAcks(std::chrono::seconds(1));
  measurement.WaitForAcks(std::chrono::seconds(1));
  status.Publish(dofc_wire_NODE_DONE, 0, row.epoch,
                 fmt::format("commands {} held {} dropped {}", pair.commands(), pair.held_terms(),
                             pair.dropped_terms()));
  status.Flush(std::chrono::seconds(1));
  std::cerr << fmt::format("dofc sa: {}: {} commands, {} fresh terms, {} held, {} left out\n", name,
                           pair.commands(), pair.fresh_terms(), pair.held_terms(),
                           pair.dropped_terms());
  if (!o.out_dir.empty()) {
    PairSummary summary;
    summary.name = name;
    summary.counts = pair.Counts();
    summary.write_failures = write_failures + status.failures();
    summary.listens_to = o.listen_to;
    summary.peer_writers_matched = peers_matched_at_start;
    summary.measurement_samples = measurement_samples;
    summary.rows_needing_unheard_stations = unheard_rows;
    summary.dds_sample_lost = peers.reader().SampleLost().total_count;
    summary.refused = refusals.Json();
    summary.refused_writers = refusals.WritersJson();
    summary.injection = injector ? injector->CountersJson() : nlohmann::json();
    WriteSummary(o.out_dir + "/" + transport::SummaryFileName(name), summary);
  }
  return 0;
}

}  // namespace dofc::nodes
