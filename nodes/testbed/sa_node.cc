#include "testbed/sa_node.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <map>
#include <optional>
#include <vector>

#include "testbed/gain_epoch_validator.hpp"
#include "transport/injecting_reader.hpp"
#include "transport/measurement_validator.hpp"
#include "transport/refusal_log.hpp"
#include "transport/sensor_validator.hpp"
#include "transport/status_validator.hpp"
#include "transport/topics.hpp"

namespace dofc::nodes {
namespace {

using Clock = std::chrono::steady_clock;

using Row = GainEpochValidator::Row;

struct Latest {
  int64_t cycle = -1;      // the step the data was published in
  int64_t data_step = -1;  // the plant step of its sensor sample
  double rate = 0.0, disp = 0.0;
};

}  // namespace

int RunSaNode(const SaNodeOptions& o) {
  InstallStopHandlers();
  const std::string name = fmt::format("sa-{}", o.station);
  const auto me = static_cast<uint32_t>(o.station);
  std::unique_ptr<transport::FaultInjector> injector = o.join.MakeInjector(name);
  transport::Participant participant(o.join.transport(name));
  transport::InjectingReader<dofc_wire_SensorSample> sensors(participant, injector.get());
  sensors.OnlyStation(me);
  transport::InjectingReader<dofc_wire_Measurement> peers(participant, injector.get());
  transport::Reader<dofc_wire_GainRow> gains(participant);
  transport::Reader<dofc_wire_NodeStatus> status_reader(participant);
  transport::Writer<dofc_wire_Measurement> measurement(participant);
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
  peers.Validate([&](const dofc_wire_Measurement& m,
                     dds_instance_handle_t w) { return peer_check.Check(m, w, sensors.ArrivedStep(me)); },
                 &refusals);
  GainEpochValidator gain_check(me, matched_by(gains.handle()));
  transport::StatusValidator status_check(matched_by(status_reader.handle()));
  DataWait wait(participant.handle());
  for (dds_entity_t r : {sensors.handle(), peers.handle(), gains.handle(), status_reader.handle()}) {
    wait.Attach(r);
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
  std::vector<transport::Sample<dofc_wire_GainRow>> rows;
  auto epoch_stations = [&] {
    peer_check.SetEpochStations(row.epoch_stations,
                                have_next ? next.epoch_stations : std::vector<uint32_t>{});
  };
  auto take_gains = [&] {
    gains.Take(rows, 16);
    const int64_t k = std::max(cycle, last_cycle);
    for (const auto& g : rows) {
      const dds_instance_handle_t w = g.info().publication_handle;
      const transport::RefusalReason why = gain_check.Offer(g.value(), w, k, row.epoch);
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
  while (!have_next) {
    if (StopRequested() || Clock::now() > gain_deadline) {
      std::cerr << "dofc sa: error: " << name << ": no gain row for station " << o.station
                << " after " << o.gain_timeout_s << " s\n";
      status.Publish(dofc_wire_NODE_FAILED, 0, 0, "no gain row");
      return 1;
    }
    wait.Wait(std::chrono::milliseconds(50));
    take_gains();
  }
  row = next;
  have_next = false;
  epoch_stations();
  // Before saying READY (the plant starts on it): the peers of the row matched both ways, so
  // their measurements of step 0 are not lost to discovery still in progress.
  if (!row.stations.empty()) {
    const auto peers_n = static_cast<uint32_t>(row.stations.size() - 1);
    const auto match_deadline = Clock::now() + std::chrono::seconds(20);
    if (!transport::WaitForMatched(measurement, peers_n, match_deadline) ||
        !transport::WaitForMatched(peers.reader(), peers_n, match_deadline)) {
      std::cerr << fmt::format("dofc sa: {}: only {} of {} peers matched after 20 s; "
                               "starting anyway\n",
                               name, peers.reader().Matched(), peers_n);
    }
  }
  status.Publish(dofc_wire_NODE_READY, 0, row.epoch,
                 row.stations.empty() ? "inactive in this epoch" : "gain row received");
  running = true;
  std::cerr << fmt::format("dofc sa: {}: epoch {} ({} terms)\n", name, row.epoch,
                           row.stations.size());

  // The newest delivered data per station: `cycle` the step it was published in, `data_step`
  // the plant step of its sensor sample (older than `cycle` under sensor-link delay).
  std::map<uint32_t, Latest> latest;
  std::vector<dofc_wire_SensorSample> own;
  std::vector<dofc_wire_Measurement> got;
  std::vector<std::pair<dofc_wire_NodeStatus, dds_sample_info_t>> st;
  own.reserve(16);
  got.reserve(64);
  int64_t cycle_sample_ns = 0;
  auto cycle_since = Clock::now();
  const auto peer_deadline = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(o.peer_deadline_s));
  int64_t commands = 0, fresh_terms = 0, held_terms = 0, dropped_terms = 0, silent = 0;
  std::vector<int64_t> age_hist;  // age of the terms used [steps], index = age
  bool done = false;

  // Every peer of the row has delivered (realtime) or at least sent (lockstep) step `cycle`.
  auto peers_complete = [&] {
    for (uint32_t j : row.stations) {
      if (j == me) continue;
      if (o.lockstep) {
        if (peers.ArrivedStep(j) < cycle) return false;
      } else {
        const auto it = latest.find(j);
        if (it == latest.end() || it->second.cycle < cycle) return false;
      }
    }
    return true;
  };
  auto answer = [&] {
    // Summed in station order, rate terms then displacement terms: the same arithmetic as
    // sim::DofcCommand, so a lockstep run reproduces the offline loop bit for bit.
    double rate_sum = 0.0;
    double disp_sum = 0.0;
    uint32_t used = 0;
    int64_t oldest = -1;
    for (size_t j = 0; j < row.stations.size(); ++j) {
      const auto it = latest.find(row.stations[j]);
      if (it == latest.end() || it->second.data_step < 0 ||
          cycle - it->second.data_step > o.max_age_steps) {
        ++dropped_terms;
        continue;
      }
      const Latest& l = it->second;
      if (l.cycle == cycle) {
        ++fresh_terms;
      } else {
        ++held_terms;
      }
      // Realtime: a peer's data may be a step newer than our own sample (age 0 then).
      const auto age = static_cast<size_t>(std::max<int64_t>(0, cycle - l.data_step));
      if (age_hist.size() <= age) age_hist.resize(age + 1, 0);
      ++age_hist[age];
      rate_sum += row.rate[j] * l.rate;
      disp_sum += row.disp[j] * l.disp;
      oldest = oldest < 0 ? l.data_step : std::min(oldest, l.data_step);
      ++used;
    }
    dofc_wire_Command c{};
    c.station = me;
    c.step = cycle;
    c.source_time_ns = NowRealtimeNs();
    c.sample_time_ns = cycle_sample_ns;
    c.sample_step = oldest;
    c.epoch = row.epoch;
    c.terms_used = used;
    c.force = -(rate_sum + disp_sum);
    command.Write(c);
    ++commands;
    last_cycle = cycle;
    cycle = -1;
  };
  auto take_peers = [&](int64_t now_cycle) {
    peers.Pull(64);
    peers.Release(got, {now_cycle, transport::NowMonotonicNs()});
    for (const auto& m : got) {
      if (m.station == me) continue;
      Latest& l = latest[m.station];
      if (m.step > l.cycle) l = {m.step, m.sample_step, m.rate, m.displacement};
    }
  };

  while (!StopRequested() && !done) {
    // Realtime: wake for the next delayed delivery as well as for DDS data.
    int64_t timeout_ns = 20'000'000;
    const int64_t next_release =
        std::min(sensors.NextReleaseNs(), peers.NextReleaseNs()) - transport::NowMonotonicNs();
    timeout_ns = std::clamp<int64_t>(next_release, 0, timeout_ns);
    if (timeout_ns > 0) wait.Wait(std::chrono::nanoseconds(timeout_ns));
    take_gains();
    sensors.Pull(16);
    // A new cycle: lockstep, the plant's step k arrived (the sample itself may be delayed or
    // dropped); realtime, a sample was delivered.
    const int64_t arrived = sensors.ArrivedStep(me);
    const transport::InjectingReader<dofc_wire_SensorSample>::Now now{
        arrived, transport::NowMonotonicNs()};
    sensors.Release(own, now);
    int64_t new_cycle = -1;
    for (const auto& s : own) {
      Latest& l = latest[me];
      if (s.step > l.data_step) l = {s.step, s.step, s.rate, s.displacement};
      cycle_sample_ns = s.source_time_ns;
      if (!o.lockstep) new_cycle = std::max(new_cycle, s.step);
    }
    if (o.lockstep && arrived > last_cycle && arrived > cycle) new_cycle = arrived;
    if (new_cycle > std::max(cycle, last_cycle)) {
      if (cycle >= 0 && !row.stations.empty()) answer();  // superseded: answer with what we have
      cycle = new_cycle;
      cycle_since = Clock::now();
      // A new epoch takes effect at its activation step, for every pair alike.
      if (have_next && cycle >= next.activation_step) {
        row = next;
        have_next = false;
        epoch_stations();
        std::cerr << fmt::format("dofc sa: {}: epoch {} from step {} ({} terms)\n", name,
                                 row.epoch, cycle, row.stations.size());
        status.Publish(dofc_wire_NODE_RUNNING, cycle, row.epoch,
                       row.stations.empty() ? "inactive in this epoch" : "epoch switched");
      }
      Latest& mine = latest[me];
      if (o.lockstep) mine.cycle = cycle;
      dofc_wire_Measurement m{};
      m.station = me;
      m.step = cycle;
      m.source_time_ns = NowRealtimeNs();
      m.sample_time_ns = cycle_sample_ns;
      m.sample_step = mine.data_step;  // -1 while no own sample was delivered yet
      m.rate = mine.rate;
      m.displacement = mine.disp;
      // A pair not part of the epoch publishes nothing: its peers would refuse it.
      if (!row.stations.empty()) measurement.Write(m);
      if (row.stations.empty()) {
        ++silent;
        last_cycle = cycle;
        cycle = -1;
      }
    }
    take_peers(cycle >= 0 ? cycle : last_cycle);
    if (cycle >= 0) {
      if (peers_complete()) {
        if (o.lockstep) take_peers(cycle);
        answer();
      } else if (Clock::now() - cycle_since > peer_deadline) {
        answer();
      }
    }
    status_reader.TakeWithInfo(st, 16);
    for (const auto& [s, info] : st) {
      if (!AcceptStatus(status_check, refusals, status_reader.handle(), s, info) ||
          !info.valid_data) {
        continue;
      }
      if (std::string(s.name) == "plant" &&
          (s.state == dofc_wire_NODE_DONE || s.state == dofc_wire_NODE_FAILED)) {
        done = true;
      }
    }
  }
  status.Publish(dofc_wire_NODE_DONE, 0, row.epoch,
                 fmt::format("commands {} held {} dropped {}", commands, held_terms,
                             dropped_terms));
  status.Flush(std::chrono::seconds(1));
  std::cerr << fmt::format("dofc sa: {}: {} commands, {} fresh terms, {} held, {} left out\n",
                           name, commands, fresh_terms, held_terms, dropped_terms);
  if (!o.out_dir.empty()) {
    nlohmann::json j = {{"name", name},
                        {"commands", commands},
                        {"silent_cycles", silent},
                        {"terms", {{"fresh", fresh_terms},
                                   {"held", held_terms},
                                   {"left_out", dropped_terms}}},
                        {"term_age_steps_histogram", age_hist},
                        {"max_age_steps", o.max_age_steps},
                        {"epoch", row.epoch},
                        {"dds_sample_lost", peers.reader().SampleLost().total_count},
                        {"refused", refusals.Json()},
                        {"refused_writers", refusals.WritersJson()},
                        {"injection", injector ? injector->CountersJson() : nlohmann::json()}};
    std::ofstream(fmt::format("{}/{}.json", o.out_dir, name)) << j.dump(2) << '\n';
  }
  return 0;
}

}  // namespace dofc::nodes
