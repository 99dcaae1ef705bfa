#include "testbed/pair_loop.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <iostream>
#include <optional>
#include <string>
#include <thread>

#include "testbed/node_summaries.hpp"
#include "transport/node_names.hpp"
#include "transport/topics.hpp"

namespace dofc::nodes {
namespace {

using Clock = std::chrono::steady_clock;
using Row = PairEpochs::Row;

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

Clock::time_point After(double seconds) {
  return Clock::now() +
         std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
}

}  // namespace

PairLoop::PairLoop(const SaNodeOptions& o, PairEndpoints& io)
    : o_(o),
      io_(io),
      pair_(io.me, o.max_age_steps, o.lockstep),
      cycle_since_(Clock::now()),
      peer_deadline_(std::chrono::duration_cast<Clock::duration>(
          std::chrono::duration<double>(o.peer_deadline_s))) {
  own_.reserve(16);
  got_.reserve(64);
}

PairLoop::~PairLoop() = default;

// The plant's statuses: its newest step, and whether it is done.
void PairLoop::TakeStatuses() {
  io_.status_reader.TakeWithInfo(statuses_, 16);
  for (const auto& [s, info] : statuses_) {
    if (!AcceptStatus(io_.status_check, &io_.status_members, io_.refusals,
                      io_.status_reader.handle(), s, info) ||
        !info.valid_data || std::string(s.name) != transport::kPlantNode) {
      continue;
    }
    plant_step_ = std::max(plant_step_, s.step);
    if (s.state == dofc_wire_NODE_DONE || s.state == dofc_wire_NODE_FAILED) done_ = true;
  }
}

// Every row of every epoch is checked (GainEpochValidator) and an epoch is taken only when all
// its rows are there and its C1, C2 are symmetric PSD; a refused epoch leaves the one in
// force, and the status says so.
void PairLoop::TakeGains() {
  io_.gains.Take(rows_, 16);
  const Row& row = epochs_.row();
  const int64_t k = std::max({cycle_, last_cycle_, plant_step_});
  for (const auto& g : rows_) {
    const dds_instance_handle_t w = g.info().publication_handle;
    transport::RefusalReason why = io_.gain_members.Check(w);
    if (why == transport::RefusalReason::kAccepted) {
      why = io_.gain_check.Offer(g.value(), w, k, row.epoch);
    }
    if (why == transport::RefusalReason::kAccepted) continue;
    io_.refusals.Count(transport::kGainTopic, why, io_.gains.handle(), w);
    if (epochs_.FirstRefusalOf(g.value().epoch)) {
      const std::string what =
          fmt::format("refused gain epoch {} (row of station {}: {}); keeping epoch {}",
                      g.value().epoch, g.value().station, transport::ReasonName(why), row.epoch);
      std::cerr << fmt::format("dofc sa: {}: {}\n", io_.name, what);
      io_.status.Publish(running_ ? dofc_wire_NODE_RUNNING : dofc_wire_NODE_STARTING, k, row.epoch,
                         what);
    }
  }
  if (std::optional<Row> r = io_.gain_check.TakeReady(row.epoch)) {
    if (epochs_.Offer(std::move(*r))) SetEpochStations();
  }
}

void PairLoop::SetEpochStations() {
  io_.peer_check.SetEpochStations(epochs_.row().epoch_stations, epochs_.NextEpochStations());
}

bool PairLoop::WaitForGainRow() {
  io_.status.Publish(dofc_wire_NODE_STARTING, 0, 0, "waiting for gain row");
  // An empty row means: this station is not part of the epoch (degraded mode after its
  // failure); the pair then stays silent.
  const auto gain_deadline = After(o_.gain_timeout_s);
  constexpr auto kPlantStatusGrace = std::chrono::seconds(10);
  const auto status_grace = Clock::now() + kPlantStatusGrace;
  while (!epochs_.has_next()) {
    if (StopRequested() || Clock::now() > gain_deadline) {
      std::cerr << "dofc sa: error: " << io_.name << ": no gain row for station " << o_.station
                << " after " << o_.gain_timeout_s << " s\n";
      io_.status.Publish(dofc_wire_NODE_FAILED, 0, 0, "no gain row");
      return false;
    }
    io_.wait.Wait(std::chrono::milliseconds(50));
    TakeStatuses();
    // Rows are judged against the plant's step: a restarted pair whose (transient-local) rows
    // arrive before the plant's status would judge them against step -1 and refuse a late
    // epoch as implausible for good, since the rows never come again. So the rows wait in the
    // reader until the plant's status is there, at most kPlantStatusGrace.
    if (plant_step_ >= 0 || Clock::now() > status_grace) {
      TakeGains();
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));  // the rows stay unread
    }
  }
  return true;
}

void PairLoop::Start() {
  epochs_.Activate();
  SetEpochStations();
  const Row& row = epochs_.row();
  // Before saying READY (the plant starts on it): the peers of the row matched both ways, so
  // their measurements of step 0 are not lost to discovery still in progress; with a recorder,
  // its readers too (the recorder's READY says it matched this pair's writers, not that they
  // matched it).
  const uint32_t recorder_n = o_.expect_recorder ? 1 : 0;
  const auto match_deadline = Clock::now() + std::chrono::seconds(20);
  if (!transport::WaitForMatched(io_.command, 1 + recorder_n, match_deadline)) {
    std::cerr << fmt::format(
        "dofc sa: {}: the command writer matched {} of {} readers (plant{}) "
        "after 20 s; starting anyway\n",
        io_.name, io_.command.Matched(), 1 + recorder_n, recorder_n ? ", recorder" : "");
  }
  if (!row.stations.empty()) {
    // Symmetric graphs: the pairs this one listens to listen to it.
    const auto peers_n =
        static_cast<uint32_t>(o_.listen_to ? o_.listen_to->size() : row.stations.size() - 1);
    if (!transport::WaitForMatched(io_.measurement, peers_n + recorder_n, match_deadline) ||
        !transport::WaitForMatched(io_.peers.reader(), peers_n, match_deadline)) {
      std::cerr << fmt::format(
          "dofc sa: {}: only {} of {} peers matched after 20 s; "
          "starting anyway\n",
          io_.name, io_.peers.reader().Matched(), peers_n);
    }
  }
  io_.status.Publish(dofc_wire_NODE_READY, 0, row.epoch,
                     row.stations.empty() ? "inactive in this epoch" : "gain row received");
  running_ = true;
  std::cerr << fmt::format("dofc sa: {}: epoch {} ({} terms)\n", io_.name, row.epoch,
                           row.stations.size());
  pair_.SetRow(row);
  CheckHeard();
  peers_matched_at_start_ = io_.peers.reader().Matched();
}

// Peers a row needs that this pair does not listen to: their terms can only be held or left
// out. Never the case for the launcher's rows (same graph); said when it happens.
void PairLoop::CheckHeard() {
  const std::vector<uint32_t> unheard = UnheardStations(pair_.NeededPeers(), o_.listen_to);
  if (unheard.empty()) return;
  ++unheard_rows_;
  std::cerr << fmt::format(
      "dofc sa: {}: error: epoch {} needs stations {} that this pair does "
      "not listen to (--listen-to {}); their terms will be left out\n",
      io_.name, epochs_.row().epoch, fmt::join(unheard, ","), fmt::join(*o_.listen_to, ","));
}

void PairLoop::Answer() {
  dofc_wire_Command c = pair_.Answer();
  c.source_time_ns = NowRealtimeNs();
  c.sample_time_ns = cycle_sample_ns_;
  if (io_.command.Write(c) != DDS_RETCODE_OK) ++write_failures_;
}

void PairLoop::TakePeers(int64_t now_cycle) {
  measurement_samples_ += io_.peers.Pull(64);
  io_.peers.Release(got_, {now_cycle, transport::NowMonotonicNs()});
  for (const auto& m : got_) pair_.PeerMeasurement(m);
}

// One pass of the cycle: deliveries in, measurement and command out. Under mu_.
void PairLoop::RunCycle() {
  io_.sensors.Pull(16);
  // A new cycle: lockstep, the plant's step k arrived (the sample itself may be delayed or
  // dropped); realtime, a sample was delivered.
  const int64_t arrived_own = io_.sensors.ArrivedStep(io_.me);
  const transport::InjectingReader<dofc_wire_SensorSample>::Now now{arrived_own,
                                                                    transport::NowMonotonicNs()};
  io_.sensors.Release(own_, now);
  int64_t new_cycle = -1;
  for (const auto& s : own_) {
    pair_.OwnSample(s.step, s.rate, s.displacement);
    cycle_sample_ns_ = s.source_time_ns;
    if (!o_.lockstep) new_cycle = std::max(new_cycle, s.step);
  }
  if (o_.lockstep) new_cycle = arrived_own;
  if (pair_.IsNewCycle(new_cycle)) BeginCycle(new_cycle);
  TakePeers(pair_.pending() ? pair_.cycle() : pair_.last_cycle());
  if (pair_.pending()) {
    if (pair_.PeersComplete([this](uint32_t j) { return io_.peers.ArrivedStep(j); })) {
      if (o_.lockstep) TakePeers(pair_.cycle());
      Answer();
    } else if (Clock::now() - cycle_since_ > peer_deadline_) {
      Answer();
    }
  }
  cycle_ = pair_.cycle();
  last_cycle_ = pair_.last_cycle();
}

// Cycle `new_cycle` begins: the pending one is answered with what it has (superseded), the
// epoch whose activation step came takes effect, and the own measurement goes out.
void PairLoop::BeginCycle(int64_t new_cycle) {
  if (pair_.pending() && pair_.active()) Answer();  // superseded: answer with what we have
  pair_.BeginCycle(new_cycle);
  cycle_since_ = Clock::now();
  // A new epoch takes effect at its activation step, for every pair alike.
  if (epochs_.ActivateAt(new_cycle)) {
    const Row& row = epochs_.row();
    pair_.SetRow(row);
    CheckHeard();
    SetEpochStations();
    std::cerr << fmt::format("dofc sa: {}: epoch {} from step {} ({} terms)\n", io_.name, row.epoch,
                             new_cycle, row.stations.size());
    io_.status.Publish(dofc_wire_NODE_RUNNING, new_cycle, row.epoch,
                       row.stations.empty() ? "inactive in this epoch" : "epoch switched");
  }
  dofc_wire_Measurement m = pair_.Measurement();
  m.source_time_ns = NowRealtimeNs();
  m.sample_time_ns = cycle_sample_ns_;
  // A pair not part of the epoch publishes nothing: its peers would refuse it.
  if (pair_.active() && io_.measurement.Write(m) != DDS_RETCODE_OK) ++write_failures_;
}

// How long the node's thread may wait: until the next delayed delivery or the pending cycle's
// peer deadline, at most 20 ms.
int64_t PairLoop::WakeTimeoutNs() {
  std::lock_guard<std::mutex> lock(mu_);
  int64_t timeout_ns = 20'000'000;
  const int64_t now_ns = transport::NowMonotonicNs();
  timeout_ns = std::min(timeout_ns,
                        std::min(io_.sensors.NextReleaseNs(), io_.peers.NextReleaseNs()) - now_ns);
  if (pair_.pending()) {
    timeout_ns = std::min<int64_t>(timeout_ns, std::chrono::duration_cast<std::chrono::nanoseconds>(
                                                   cycle_since_ + peer_deadline_ - Clock::now())
                                                       .count() +
                                                   1000);
  }
  return timeout_ns;
}

void PairLoop::Run() {
  if (io_.reaction == runtime::DataListener::Reaction::kListener) {
    auto react = [this]() noexcept {
      if (in_cycle) return;  // re-entered by the local delivery of our own write
      CycleLock lock(mu_);
      RunCycle();
    };
    listeners_.push_back(std::make_unique<runtime::DataListener>(io_.sensors.handle(),
                                                                 transport::kSensorTopic, react));
    listeners_.push_back(std::make_unique<runtime::DataListener>(
        io_.peers.handle(), transport::kMeasurementTopic, react));
  }
  while (!StopRequested() && !done_) {
    // Wake for the next delayed delivery and the peer deadline as well as for DDS data.
    const int64_t timeout_ns = WakeTimeoutNs();
    if (timeout_ns > 0) io_.wait.Wait(std::chrono::nanoseconds(timeout_ns));
    {
      CycleLock lock(mu_);
      TakeGains();
      RunCycle();
    }
    TakeStatuses();
  }
  listeners_.clear();  // no callback runs from here on
}

int PairLoop::Finish() {
  // DONE only once every reliable reader (the recorder) has what this pair wrote: the recorder
  // stops when every node is DONE, and must not stop before the last command reached it.
  io_.command.WaitForAcks(std::chrono::seconds(1));
  io_.measurement.WaitForAcks(std::chrono::seconds(1));
  io_.status.Publish(dofc_wire_NODE_DONE, 0, epochs_.row().epoch,
                     fmt::format("commands {} held {} dropped {}", pair_.commands(),
                                 pair_.held_terms(), pair_.dropped_terms()));
  io_.status.Flush(std::chrono::seconds(1));
  std::cerr << fmt::format("dofc sa: {}: {} commands, {} fresh terms, {} held, {} left out\n",
                           io_.name, pair_.commands(), pair_.fresh_terms(), pair_.held_terms(),
                           pair_.dropped_terms());
  if (o_.out_dir.empty()) return 0;
  PairSummary summary;
  summary.name = io_.name;
  summary.counts = pair_.Counts();
  summary.write_failures = write_failures_ + io_.status.failures();
  summary.listens_to = o_.listen_to;
  summary.peer_writers_matched = peers_matched_at_start_;
  summary.measurement_samples = measurement_samples_;
  summary.rows_needing_unheard_stations = unheard_rows_;
  summary.dds_sample_lost = io_.peers.reader().SampleLost().total_count;
  summary.refused = io_.refusals.Json();
  summary.refused_writers = io_.refusals.WritersJson();
  summary.injection = io_.injector ? io_.injector->CountersJson() : nlohmann::json();
  WriteSummary(o_.out_dir + "/" + transport::SummaryFileName(io_.name), summary);
  return 0;
}

}  // namespace dofc::nodes
