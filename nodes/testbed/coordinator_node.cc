#include "testbed/coordinator_node.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <vector>

#include "design/design_command.hpp"
#include "testbed/node_summaries.hpp"
#include "testbed/pair_health.hpp"
#include "testbed/run_model.hpp"
#include "transport/fault_plan.hpp"
#include "transport/node_names.hpp"
#include "transport/refusal_log.hpp"
#include "transport/status_validator.hpp"
#include "transport/topics.hpp"

namespace dofc::nodes {
namespace {

using Clock = std::chrono::steady_clock;

struct GainSet {
  std::vector<int> stations;
  Eigen::MatrixXd c1, c2;
  std::string method;
  bool certified = false;
  double design_ms = 0.0;
};

// Gains for the live stations: a fresh design for them (the first m targets), certified by
// Theorem 2.1 like the original; if that fails (Theta_I singular for these stations), the
// original gains' principal submatrix, which is symmetric positive definite as a principal
// submatrix of one, so Theorem 2.1 still holds.
GainSet DesignFor(const RunModel& m, const std::vector<int>& live) {
  const auto t0 = Clock::now();
  GainSet g;
  g.stations = live;
  const auto& all = m.design.stations;
  if (live == all) {
    g.c1 = m.design.gains.rate;
    g.c2 = m.design.gains.displacement;
    g.method = "original design";
    g.certified = m.design.certificate.stable;
    return g;
  }
  const auto k = static_cast<Eigen::Index>(live.size());
  if (k > 0) {
    design::DesignProblem p = m.problem;
    p.stations = live;
    p.place = 0;
    // The same graph: the pairs subscribed for it (RunModel::ListenTo).
    p.communication = design::RestrictedSpec(m.design.communication, all, live);
    p.communication_origin = "degraded mode: the run's communication graph restricted to "
                             "the live stations";
    auto head = [&](std::vector<double>& v) {
      if (!v.empty()) v.resize(std::min(v.size(), live.size()));
    };
    head(p.added_damping);
    head(p.rate_diag);
    head(p.displacement_diag);
    try {
      const design::DesignResult r = design::RunDesign(p);
      if (r.certificate.stable) {
        g.c1 = r.gains.rate;
        g.c2 = r.gains.displacement;
        g.method = fmt::format("redesign for stations {}", fmt::join(live, ","));
        g.certified = true;
      } else {
        g.method = "redesign not certified (" + r.certificate.basis + "); ";
      }
    } catch (const std::exception& e) {
      g.method = std::string("redesign failed (") + e.what() + "); ";
    }
  }
  if (!g.certified) {
    std::vector<Eigen::Index> idx;
    for (int s : live) {
      idx.push_back(std::find(all.begin(), all.end(), s) - all.begin());
    }
    g.c1.resize(k, k);
    g.c2.resize(k, k);
    for (Eigen::Index i = 0; i < k; ++i) {
      for (Eigen::Index j = 0; j < k; ++j) {
        g.c1(i, j) = m.design.gains.rate(idx[static_cast<size_t>(i)], idx[static_cast<size_t>(j)]);
        g.c2(i, j) =
            m.design.gains.displacement(idx[static_cast<size_t>(i)], idx[static_cast<size_t>(j)]);
      }
    }
    g.method += "principal submatrix of the original gains";
    g.certified = m.design.certificate.stable;
  }
  g.design_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  return g;
}

}  // namespace

int RunCoordinatorNode(const CoordinatorNodeOptions& o) {
  InstallStopHandlers();
  const RunModel model =
      LoadRunModel(o.scenario, o.mode, o.rate_hz, o.duration_s, PlantCheck::kSkip);
  transport::Participant participant(o.join.transport(transport::kCoordinatorNode));
  StatusPublisher status(participant, transport::kCoordinatorNode);
  const auto& cert = model.design.certificate;
  if (!cert.stable && !o.allow_unstable) {
    const std::string why = fmt::format("certificate does not hold: {}", cert.basis);
    std::cerr << "dofc coordinator: refusing to distribute gains: " << why << '\n';
    status.Publish(dofc_wire_NODE_FAILED, 0, 0, why);
    status.Flush(std::chrono::seconds(2));
    return kExitNotCertified;
  }
  transport::Writer<dofc_wire_GainRow> writer(participant);
  transport::Reader<dofc_wire_NodeStatus> status_reader(participant);
  const std::vector<int>& all = model.design.stations;

  CoordinatorSummary summary;
  uint32_t epoch = 0;
  std::vector<int> current;
  // Publishes `g` under a new epoch from `activation_step`: rows for its stations, empty rows
  // for the others (so a pair that restarts reads "not in this epoch" from the history).
  auto publish = [&](const GainSet& g, int64_t activation_step, const std::string& reason) {
    ++epoch;
    const auto k = static_cast<Eigen::Index>(g.stations.size());
    std::vector<uint32_t> st(g.stations.begin(), g.stations.end());
    for (int station : all) {
      const auto it = std::find(g.stations.begin(), g.stations.end(), station);
      const bool in = it != g.stations.end();
      const Eigen::Index i = in ? it - g.stations.begin() : 0;
      std::vector<double> c1, c2;
      if (in) {
        for (Eigen::Index j = 0; j < k; ++j) {
          c1.push_back(g.c1(i, j));
          c2.push_back(g.c2(i, j));
        }
      }
      const auto len = in ? static_cast<uint32_t>(k) : 0u;
      dofc_wire_GainRow row{};
      row.station = static_cast<uint32_t>(station);
      row.epoch = epoch;
      row.activation_step = activation_step;
      row.stations = {len, len, st.data(), false};
      row.rate_gain = {len, len, c1.data(), false};
      row.displacement_gain = {len, len, c2.data(), false};
      const dds_return_t rc = writer.Write(row);
      if (rc < 0) {
        std::cerr << fmt::format("dofc coordinator: error: dds_write(dofc/gain, station {}, "
                                 "epoch {}): {}\n",
                                 station, epoch, dds_strretcode(rc));
      }
    }
    current = g.stations;
    summary.epochs.push_back({.epoch = epoch,
                              .stations = g.stations,
                              .activation_step = activation_step,
                              .reason = reason,
                              .method = g.method,
                              .certified = g.certified,
                              .design_ms = g.design_ms,
                              .published_wall_ns = NowRealtimeNs()});
    std::cerr << fmt::format("dofc coordinator: epoch {} ({}) for stations {} from step {}: {}\n",
                             epoch, reason, fmt::join(g.stations, ","), activation_step,
                             g.method);
  };
  publish(DesignFor(model, all), 0, "initial design");

  // Single-failure contingencies, ready before they are needed. READY (the plant's start
  // gate: its step 0 and the pairs' first deadlines wait for it) only once they are: each is
  // a design of its own (modal analysis included; seconds at 100,000 DOF) that would otherwise
  // share the CPU with the loop's first seconds, and this node reads no status, so it could
  // not fail over, until they are done. The gains are out already; STARTING says so.
  status.Publish(dofc_wire_NODE_STARTING, 0, epoch,
                 fmt::format("{} gain rows out; precomputing {} contingency designs", all.size(),
                             all.size() > 1 ? all.size() : 0));
  const auto t0 = Clock::now();
  std::map<int, GainSet> contingency;
  if (all.size() > 1) {
    for (int dead : all) {
      if (StopRequested()) break;  // the run ends before it starts: no READY to give
      std::vector<int> live;
      for (int s : all) {
        if (s != dead) live.push_back(s);
      }
      contingency[dead] = DesignFor(model, live);
    }
  }
  const double contingency_ms =
      std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  status.Publish(dofc_wire_NODE_READY, 0, epoch,
                 fmt::format("{} gain rows, {} contingencies in {:.0f} ms", all.size(),
                             contingency.size(), contingency_ms));
  std::cerr << fmt::format("dofc coordinator: {} contingencies precomputed in {:.0f} ms\n",
                           contingency.size(), contingency_ms);

  // A node's status counts only from the writer pinned for its name (StatusValidator).
  transport::RefusalLog refusals;
  transport::StatusValidator status_check([reader = status_reader.handle()](
                                              dds_instance_handle_t w) {
    return transport::PublicationMatched(reader, w);
  });
  // In a plain run only the run's own nodes count (RunMembership: the run's key).
  transport::RunMembership status_members =
      transport::RunMembership::ForReader(status_reader.handle(), MembershipKey(participant));
  DataWait wait(participant.handle());
  wait.Attach(status_reader.handle());
  std::vector<std::pair<dofc_wire_NodeStatus, dds_sample_info_t>> got;
  PairHealth health(all);
  int64_t plant_step = -1, prev_plant_step = -1;
  auto plant_seen = Clock::now(), prev_plant_seen = Clock::now();
  auto heartbeat = Clock::now();
  bool done = false;
  while (!StopRequested() && !done) {
    wait.Wait(std::chrono::milliseconds(20));
    status_reader.TakeWithInfo(got, 64);
    bool changed = false;
    bool restored = false;
    for (const auto& [s, info] : got) {
      if (!AcceptStatus(status_check, &status_members, refusals, status_reader.handle(), s, info)) {
        continue;
      }
      const std::string name = s.name;
      if (name == transport::kPlantNode) {
        if (!info.valid_data) continue;
        if (s.state == dofc_wire_NODE_DONE || s.state == dofc_wire_NODE_FAILED) done = true;
        if (s.state == dofc_wire_NODE_RUNNING && s.step > plant_step) {
          prev_plant_step = plant_step;
          prev_plant_seen = plant_seen;
          plant_step = s.step;
          plant_seen = Clock::now();
        }
        continue;
      }
      const auto station = static_cast<int>(transport::StationOfNode(name));
      const PairHealth::Event event =
          health.Observe(station, info.valid_data, s.state, info.instance_state);
      if (event == PairHealth::Event::kLost || event == PairHealth::Event::kFailed) {
        const bool lost = event == PairHealth::Event::kLost;
        changed = true;
        summary.detections.push_back({.node = name,
                                      .event = lost ? "liveliness_lost" : "failed",
                                      .plant_step = plant_step,
                                      .wall_ns = NowRealtimeNs()});
        std::cerr << fmt::format("dofc coordinator: {} {} (plant near step {})\n", name,
                                 lost ? "lost liveliness" : "failed", plant_step);
      } else if (event == PairHealth::Event::kBack) {
        changed = restored = true;
        summary.detections.push_back(
            {.node = name, .event = "back", .plant_step = plant_step, .wall_ns = NowRealtimeNs()});
        std::cerr << fmt::format("dofc coordinator: {} is back\n", name);
      }
    }
    if (changed && !done) {
      const std::vector<int> live = health.Live();
      const std::set<int>& down = health.down();
      if (live != current) {
        // The plant's step now, from its last two status samples, plus the margin.
        double steps_per_s = model.rate_hz;
        if (prev_plant_step >= 0 && plant_seen > prev_plant_seen) {
          steps_per_s = static_cast<double>(plant_step - prev_plant_step) /
                        std::chrono::duration<double>(plant_seen - prev_plant_seen).count();
        }
        const double ahead_s =
            std::chrono::duration<double>(Clock::now() - plant_seen).count() +
            (restored ? o.restore_margin_s : o.failover_margin_s);
        const int64_t activation =
            std::max<int64_t>(plant_step, 0) +
            static_cast<int64_t>(std::ceil(steps_per_s * ahead_s)) + 1;
        GainSet g;
        if (down.size() == 1 && contingency.count(*down.begin())) {
          g = contingency[*down.begin()];
          g.method = "precomputed: " + g.method;
        } else {
          g = DesignFor(model, live);
        }
        publish(g, activation,
                live == all ? "all pairs back" : fmt::format("pairs down: {}", fmt::join(down, ",")));
      }
    }
    if (Clock::now() - heartbeat > std::chrono::milliseconds(500)) {
      status.Publish(dofc_wire_NODE_READY, 0, epoch, "");
      heartbeat = Clock::now();
    }
  }
  status.Publish(dofc_wire_NODE_DONE, 0, epoch, "");
  status.Flush(std::chrono::seconds(1));
  if (!o.out_dir.empty()) {
    summary.contingencies_precomputed = contingency.size();
    summary.refused = refusals.Json();
    summary.refused_writers = refusals.WritersJson();
    summary.contingencies_ms = contingency_ms;
    summary.status_lease_s = std::chrono::duration<double>(transport::kDefaultStatusLease).count();
    WriteSummary(o.out_dir + "/" + transport::SummaryFileName(transport::kCoordinatorNode),
                 summary);
  }
  return 0;
}

}  // namespace dofc::nodes
