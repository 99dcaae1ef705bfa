#include "testbed/sa_node.hpp"

#include <fmt/format.h>

#include <iostream>
#include <map>
#include <vector>

#include "transport/topics.hpp"

namespace dofc::nodes {
namespace {

using Clock = std::chrono::steady_clock;

struct Row {
  uint32_t epoch = 0;
  int64_t activation_step = 0;
  std::vector<uint32_t> stations;
  std::vector<double> rate, disp;
};

Row FromWire(const dofc_wire_GainRow& g) {
  Row r;
  r.epoch = g.epoch;
  r.activation_step = g.activation_step;
  r.stations.assign(g.stations._buffer, g.stations._buffer + g.stations._length);
  r.rate.assign(g.rate_gain._buffer, g.rate_gain._buffer + g.rate_gain._length);
  r.disp.assign(g.displacement_gain._buffer,
                g.displacement_gain._buffer + g.displacement_gain._length);
  return r;
}

struct Latest {
  int64_t step = -1;
  double rate = 0.0, disp = 0.0;
};

}  // namespace

int RunSaNode(const SaNodeOptions& o) {
  InstallStopHandlers();
  const std::string name = fmt::format("sa-{}", o.station);
  transport::Participant participant(o.join.transport());
  transport::Reader<dofc_wire_SensorSample> sensors(participant);
  transport::Reader<dofc_wire_Measurement> peers(participant);
  transport::Reader<dofc_wire_GainRow> gains(participant);
  transport::Reader<dofc_wire_NodeStatus> status_reader(participant);
  transport::Writer<dofc_wire_Measurement> measurement(participant);
  transport::Writer<dofc_wire_Command> command(participant);
  StatusPublisher status(participant, name);
  DataWait wait(participant.handle());
  for (dds_entity_t r : {sensors.handle(), peers.handle(), gains.handle(), status_reader.handle()}) {
    wait.Attach(r);
  }
  status.Publish(dofc_wire_NODE_STARTING, 0, 0, "waiting for gain row");

  // The gain row (transient-local: also after a restart).
  Row row, next;
  bool have_next = false;
  std::vector<transport::Sample<dofc_wire_GainRow>> rows;
  auto take_gains = [&] {
    gains.Take(rows, 16);
    for (const auto& g : rows) {
      if (g.value().station != static_cast<uint32_t>(o.station)) continue;
      Row r = FromWire(g.value());
      if (r.stations.size() != r.rate.size() || r.stations.size() != r.disp.size()) {
        std::cerr << fmt::format("dofc sa: {}: gain row of epoch {} has {} stations, {} C1 and "
                                 "{} C2 entries; ignored\n",
                                 name, r.epoch, r.stations.size(), r.rate.size(), r.disp.size());
        continue;
      }
      if (r.epoch > row.epoch) {
        next = std::move(r);
        have_next = true;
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
  status.Publish(dofc_wire_NODE_READY, 0, row.epoch, "gain row received");

  std::map<uint32_t, Latest> latest;  // by station, from peers and self
  std::vector<dofc_wire_SensorSample> own;
  std::vector<dofc_wire_Measurement> got;
  std::vector<dofc_wire_NodeStatus> st;
  own.reserve(16);
  got.reserve(64);
  int64_t pending_step = -1;
  int64_t pending_sample_ns = 0;
  auto pending_since = Clock::now();
  const auto peer_deadline = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(o.peer_deadline_s));
  int64_t commands = 0, held_terms = 0, dropped_terms = 0;
  bool done = false;

  auto try_command = [&](bool deadline_passed) {
    // Summed in station order, rate terms then displacement terms: the same arithmetic as
    // sim::DofcCommand, so a lockstep run reproduces the offline loop bit for bit.
    double rate_sum = 0.0;
    double disp_sum = 0.0;
    uint32_t used = 0;
    for (size_t j = 0; j < row.stations.size(); ++j) {
      const auto it = latest.find(row.stations[j]);
      const bool fresh = it != latest.end() && it->second.step == pending_step;
      if (!fresh && !deadline_passed) return false;
      if (!fresh) {
        if (it != latest.end() && pending_step - it->second.step <= o.max_age_steps &&
            it->second.step >= 0) {
          ++held_terms;
        } else {
          ++dropped_terms;
          continue;
        }
      }
      rate_sum += row.rate[j] * it->second.rate;
      disp_sum += row.disp[j] * it->second.disp;
      ++used;
    }
    dofc_wire_Command c{};
    c.station = static_cast<uint32_t>(o.station);
    c.step = pending_step;
    c.source_time_ns = NowRealtimeNs();
    c.sample_time_ns = pending_sample_ns;
    c.epoch = row.epoch;
    c.terms_used = used;
    c.force = -(rate_sum + disp_sum);
    command.Write(c);
    ++commands;
    pending_step = -1;
    return true;
  };

  while (!StopRequested() && !done) {
    wait.Wait(std::chrono::milliseconds(20));
    take_gains();
    sensors.Take(own, 16);
    for (const auto& s : own) {
      if (s.station != static_cast<uint32_t>(o.station)) continue;
      dofc_wire_Measurement m{};
      m.station = s.station;
      m.step = s.step;
      m.source_time_ns = NowRealtimeNs();
      m.sample_time_ns = s.source_time_ns;
      m.rate = s.rate;
      m.displacement = s.displacement;
      measurement.Write(m);
      latest[s.station] = {s.step, s.rate, s.displacement};
      if (pending_step >= 0) try_command(/*deadline_passed=*/true);  // superseded
      pending_step = s.step;
      pending_sample_ns = s.source_time_ns;
      pending_since = Clock::now();
      // A new epoch takes effect at its activation step, for every pair alike.
      if (have_next && s.step >= next.activation_step) {
        row = next;
        have_next = false;
      }
    }
    peers.Take(got, 64);
    for (const auto& m : got) {
      if (m.station == static_cast<uint32_t>(o.station)) continue;
      Latest& l = latest[m.station];
      if (m.step > l.step) l = {m.step, m.rate, m.displacement};
    }
    if (pending_step >= 0) try_command(Clock::now() - pending_since > peer_deadline);
    status_reader.Take(st, 16);
    for (const auto& s : st) {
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
  std::cerr << fmt::format("dofc sa: {}: {} commands, {} peer terms held, {} left out\n", name,
                           commands, held_terms, dropped_terms);
  return 0;
}

}  // namespace dofc::nodes
