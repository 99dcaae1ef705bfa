#include "testbed/run_report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "report/html_report.hpp"
#include "testbed/node_summaries.hpp"
#include "testbed/run_analysis.hpp"
#include "testbed/trajectory_digest.hpp"
#include "transport/node_names.hpp"

namespace dofc::nodes {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Percentiles of a histogram indexed by value (ages in steps).
json HistogramSummary(const std::vector<int64_t>& hist) {
  uint64_t total = 0;
  for (const int64_t c : hist) total += static_cast<uint64_t>(c);
  json s = {{"count", total}, {"histogram", hist}};
  if (total == 0) return s;
  auto quantile = [&](double q) {
    const auto target = static_cast<uint64_t>(std::ceil(q * static_cast<double>(total)));
    uint64_t acc = 0;
    for (size_t i = 0; i < hist.size(); ++i) {
      acc += static_cast<uint64_t>(hist[i]);
      if (acc >= std::max<uint64_t>(target, 1)) return static_cast<int64_t>(i);
    }
    return static_cast<int64_t>(hist.size()) - 1;
  };
  s["p50"] = quantile(0.5);
  s["p99"] = quantile(0.99);
  s["max"] = static_cast<int64_t>(hist.size()) - 1;
  return s;
}

// What a node's summary says it refused: `refused` {topic: {reason: count}} and, per writer,
// `refused_writers` (transport::RefusalLog's documents).
struct NodeRefusals {
  std::string name;
  json refused;
  json refused_writers;
};

// The nodes' refused samples summed and, per writer, with the node that refused.
std::pair<json, json> MergeRefusals(const std::vector<NodeRefusals>& nodes) {
  json refused = json::object();
  json writers = json::array();
  for (const NodeRefusals& n : nodes) {
    if (n.refused.is_object()) {
      for (const auto& [topic, reasons] : n.refused.items()) {
        for (const auto& [reason, count] : reasons.items()) {
          json& sum = refused[topic][reason];
          sum = (sum.is_null() ? uint64_t{0} : sum.get<uint64_t>()) + count.get<uint64_t>();
        }
      }
    }
    if (!n.refused_writers.is_array()) continue;
    for (json w : n.refused_writers) {
      w["node"] = n.name;
      writers.push_back(std::move(w));
    }
  }
  return {refused, writers};
}

// What every node counted: injected events (by link), what never arrived, what DDS lost,
// what was refused, and the age of the data that was used. A pair whose summary is damaged
// gets an `error`; a missing one is left out.
json NetworkReport(const RunModel& m, const fs::path& out, const std::optional<PlantSummary>& plant,
                   const std::optional<CoordinatorSummary>& coordinator) {
  std::vector<NodeRefusals> refusals;
  if (plant) refusals.push_back({transport::kPlantNode, plant->refused, plant->refused_writers});
  json links = json::array();
  json totals = {{"received", 0},   {"injected_dropped", 0}, {"delayed", 0},
                 {"duplicated", 0}, {"reordered", 0},        {"not_arrived", 0}};
  uint64_t dds_lost = plant ? plant->dds_sample_lost : 0;
  // The fault injector's counters (transport::FaultInjector::CountersJson), null without one.
  auto add = [&](const json& inj) {
    if (!inj.is_object()) return;
    for (const auto& l : inj["links"]) links.push_back(l);
    for (auto& [k, v] : totals.items()) v = v.get<uint64_t>() + inj["totals"][k].get<uint64_t>();
  };
  if (plant) add(plant->injection);
  json pairs = json::array();
  for (int st : m.design.stations) {
    const fs::path f = out / transport::SummaryFileName(transport::PairNodeName(st));
    if (!fs::exists(f)) continue;
    try {
      const PairSummary sa = ReadPairSummary(f);
      refusals.push_back({transport::PairNodeName(st), sa.refused, sa.refused_writers});
      add(sa.injection);
      dds_lost += sa.dds_sample_lost;
      pairs.push_back({{"name", sa.name},
                       {"commands", sa.counts.commands},
                       {"terms", sa.counts.terms},
                       {"write_failures", sa.write_failures},
                       {"listens_to", ListensToJson(sa.listens_to)},
                       {"peer_writers_matched", sa.peer_writers_matched},
                       {"measurement_samples", sa.measurement_samples},
                       {"term_age_steps", HistogramSummary(sa.counts.term_age_steps_histogram)}});
    } catch (const SummaryError& e) {
      pairs.push_back({{"name", transport::PairNodeName(st)}, {"error", e.what()}});
    } catch (const json::exception& e) {
      pairs.push_back({{"name", transport::PairNodeName(st)}, {"error", e.what()}});
    }
  }
  if (coordinator) {
    refusals.push_back(
        {transport::kCoordinatorNode, coordinator->refused, coordinator->refused_writers});
  }
  auto [refused, refused_writers] = MergeRefusals(refusals);
  return {{"injected", totals},
          {"links", links},
          {"refused", refused},
          {"refused_writers", refused_writers},
          {"dds_sample_lost", dds_lost},
          {"definitions",
           "injected_*: done on purpose by the fault injector (receiving side); not_arrived: "
           "steps that never reached a node (lost inside DDS/the network or superseded); "
           "dds_sample_lost: Cyclone's sample-lost status of the readers; refused: samples a "
           "node's validator refused, {topic: {reason: count}}, each writer in refused_writers"},
          {"max_data_age_steps", m.max_age_steps()},
          {"xmit_loss", m.network.xmit_loss},
          {"command_age_steps", HistogramSummary(plant ? plant->commands.command_age_steps_histogram
                                                       : std::vector<int64_t>{})},
          {"pairs", pairs}};
}

// The graph the gains were designed for and what flowed on it: measurement samples the pairs
// took per plant step (2 |E| in a clean lockstep run), null with a reason when unknown.
json CommunicationReport(const RunModel& m, const json& pairs, int64_t steps) {
  const auto& g = m.design.communication;
  json edges = json::array();
  for (const auto& [i, j] : g.edges) {
    edges.push_back(
        {m.design.stations[static_cast<size_t>(i)], m.design.stations[static_cast<size_t>(j)]});
  }
  json c = {{"spec", g.spec}, {"edges", edges}, {"messages_per_step", g.messages_per_step()}};
  uint64_t samples = 0;
  std::string why;
  for (const auto& p : pairs) {
    if (!p.contains("measurement_samples") || !p["measurement_samples"].is_number()) {
      why = fmt::format("{} reported no measurement count", p.value("name", std::string("a pair")));
      break;
    }
    samples += p["measurement_samples"].get<uint64_t>();
  }
  if (why.empty() && pairs.size() != m.design.stations.size()) why = "a pair's output is missing";
  if (why.empty() && steps <= 0) why = "the plant ran no step";
  c["measurement_messages_per_step"] =
      why.empty() ? json(static_cast<double>(samples) / static_cast<double>(steps)) : json(nullptr);
  if (!why.empty()) c["measurement_messages_note"] = why;
  c["definition"] =
      "spec/edges: the design's communication graph (station pairs); messages_per_step: one "
      "measurement each way per edge; measurement_messages_per_step: the measurement samples "
      "the pairs took from DDS, summed over pairs, per plant step";
  return c;
}

// A loop with random faults, outages or crashes is time-varying: no fixed map to identify.
bool TimeVarying(const RunModel& m, const transport::FaultPlan& plan) {
  bool tv = !plan.partitions.empty() || !m.network.crashes.empty() ||
            !m.network.link_cuts.empty() || m.network.xmit_loss > 0.0;
  for (const auto& r : plan.rules) {
    tv = tv || r.loss > 0 || r.burst.enabled || r.duplicate > 0 || r.reorder > 0 ||
         r.jitter.kind != transport::JitterSpec::Kind::kNone || r.start_s > 0 ||
         std::isfinite(r.end_s);
  }
  return tv;
}

// A field of plant.json, null when the plant wrote none (it was killed, or is still running).
template <typename T>
json Known(const std::optional<PlantSummary>& plant, T PlantSummary::*field) {
  return plant ? json((*plant).*field) : json(nullptr);
}
template <typename T>
json Known(const std::optional<PlantSummary>& plant, T CommandCountsSummary::*field) {
  return plant ? json(plant->commands.*field) : json(nullptr);
}

// Why the run stopped before its end when the plant says so or cannot: "" otherwise.
std::string StopReason(const std::optional<PlantSummary>& plant, const TrajectoryDigest& t) {
  if (!plant) {
    return fmt::format(
        "the plant wrote no plant.json (killed, or still running): trajectory.csv has {} whole "
        "rows{}; nothing after them is known",
        t.rows, t.partial_rows > 0 ? " and a cut last line (skipped)" : "");
  }
  if (plant->stop_reason) {
    return fmt::format("{}: {}", *plant->stop_reason,
                       plant->trajectory.error.value_or("see plant.log"));
  }
  return "";
}

// report.json `trajectory`: what the file holds and what the report used of it.
json TrajectoryReport(const std::optional<PlantSummary>& plant, const TrajectoryDigest& t) {
  const TrajectoryFileSummary* written = plant ? &plant->trajectory : nullptr;
  return {{"rows", t.rows},
          {"partial_rows", t.partial_rows},
          {"status", written ? json(written->status) : json(nullptr)},
          {"bytes", written ? json(written->bytes) : json(nullptr)},
          {"max_bytes", written ? NullableJson(written->max_bytes) : json(nullptr)},
          {"error", written ? NullableJson(written->error) : json(nullptr)},
          {"identification_rows", t.identify_rows},
          {"definition",
           "rows: whole rows of trajectory.csv (streamed by the plant); identification_rows: "
           "the first rows the identification used (at most " +
               std::to_string(TrajectoryDigest::kMaxIdentifyRows) +
               "); status capped: the file stopped at max_bytes and the run went on"}};
}

}  // namespace

json RunReport(const RunModel& m, const fs::path& out, const std::optional<PlantSummary>& plant,
               const TrajectoryDigest& t, const json& nodes, const transport::FaultPlan& plan,
               const design::SampledPrediction& predicted, const Eigen::MatrixXi& delays,
               bool interrupted, const Progress& progress, const std::atomic<int>& signal) {
  json report;
  report["scenario"] = m.problem.structure.name;
  report["stations"] = m.design.stations;
  // coordinator.json, when there is one to read (a damaged one is left out, as a missing one).
  std::optional<CoordinatorSummary> coordinator;
  const fs::path coordinator_json = out / transport::SummaryFileName(transport::kCoordinatorNode);
  if (fs::exists(coordinator_json)) {
    try {
      coordinator = ReadCoordinatorSummary(coordinator_json);
    } catch (const SummaryError&) {
    }
  }
  const sim::DiscretePlant dp = m.MakePlant();
  std::vector<int> lags{0};
  for (Eigen::Index i = 0; i < delays.size(); ++i) {
    const int d = delays.data()[i];
    if (d <= m.max_age_steps() && std::find(lags.begin(), lags.end(), d) == lags.end()) {
      lags.push_back(d);
    }
  }
  std::sort(lags.begin(), lags.end());
  // Measured: the identified loop (plant map and applied law) or the energy envelopes.
  if (signal.load() != 0) interrupted = true;
  progress.Note("report: identifying the loop from the record");
  const ModesReport measured = signal.load() == 0 ? MeasureModes(m, dp, predicted, delays, t.states,
                                                                 t.forces, TimeVarying(m, plan))
                                                  : ModesReport{};
  json modes = json::array();
  for (const auto& mm : measured.modes) modes.push_back(ModeToJson(mm));
  report["modes"] = modes;
  report["measured_method"] = measured.method;
  report["measured_method_why"] = measured.why;
  report["identification"] = measured.identification;
  report["modes_method"] =
      "predicted: eigenvalues of the exact ZOH sampled loop at the run's rate with the fault "
      "plan's constant per-term delays; measured (identified): the plant's one-step map "
      "x_{k+1} = A x_k + B u_k and the applied law u_i(k) = -sum_j C_ij z_j(k - D_ij), both fit "
      "by least squares to the recorded modal state and applied forces (plant_state), closed "
      "with the same delays, its pole nearest to the predicted one, used only where the record "
      "determines it (the record's first and last 60 % identify the same damping within 2 % + "
      "1e-4; measured_uncertainty is their largest difference); measured (modal_fit), where it "
      "does not: the least-squares one-step map of the mode's own coordinates, used when its "
      "fits on the record's first and last 60 % differ from the whole record's by at most 30 % "
      "of the value (measured_uncertainty: that difference); measured "
      "(envelope), for a time-varying loop or a plant whose lag/actuator states are not "
      "recorded: the slope of each mode's energy envelope; null with measured_note when the "
      "record cannot determine it (measured_by per mode)";
  const bool predicted_stable = m.design.certificate.stable && predicted.stable();
  report["verdict"] = JudgeRun(predicted_stable, t.energy, plant ? &plant->interlock : nullptr,
                               interrupted, StopReason(plant, t))
                          .ToJson();
  report["trajectory"] = TrajectoryReport(plant, t);
  if (report["trajectory"]["status"] == "capped") {
    report["verdict"]["reason"] =
        report["verdict"]["reason"].get<std::string>() +
        fmt::format(" (trajectory.csv capped after {} rows: judged over those)", t.rows);
  }
  report["loop_delay_steps"] = {{"max", delays.size() > 0 ? delays.maxCoeff() : 0},
                                {"lags", lags}};
  report["energy"] = {{"initial", t.rows > 0 ? json(t.energy.initial_j) : json(nullptr)},
                      {"final", t.rows > 0 ? json(t.energy.final_j) : json(nullptr)},
                      {"definition", "thesis eq. 2.66, sum over the simulated modes"}};
  using C = CommandCountsSummary;
  report["loop"] = {{"mode", plant                            ? plant->mode
                             : m.mode == ClockMode::kRealtime ? "realtime"
                                                              : "lockstep"},
                    {"rate_hz", plant ? plant->rate_hz : m.rate_hz},
                    {"steps", Known(plant, &PlantSummary::steps)},
                    {"latency_us", Known(plant, &C::latency_us)},
                    {"late_latency_us", Known(plant, &C::late_latency_us)},
                    {"latency_definition",
                     "plant: sensor sample published -> command taken, every command timed "
                     "(on time or late; late_latency_us: those after their step's deadline)"},
                    {"untimed_commands", Known(plant, &C::untimed_commands)},
                    {"plant_write_failures", Known(plant, &PlantSummary::write_failures)},
                    {"late", Known(plant, &C::late)},
                    {"missing", Known(plant, &C::missing)},
                    {"held", Known(plant, &C::held)},
                    {"stale", Known(plant, &C::stale)},
                    {"saturated", Known(plant, &PlantSummary::saturated)},
                    {"dds_sample_lost", Known(plant, &PlantSummary::dds_sample_lost)},
                    {"events", Known(plant, &C::events)}};
  report["nodes"] = nodes;
  report["certificate"] = {
      {"stable", m.design.certificate.stable},
      {"theorem_2_1", m.design.certificate.theorem_2_1},
      {"basis", m.design.certificate.basis},
      {"sampled",
       {{"rate_hz", m.rate_hz},
        {"spectral_radius", std::isfinite(predicted.spectral_radius)
                                ? json(predicted.spectral_radius)
                                : json(nullptr)},
        {"stable", predicted.stable()},
        {"delay_steps", predicted.delay_steps},
        {"definition", "the exact ZOH loop at the run's rate with pair masses, sensor lag, "
                       "actuators and the fault plan's constant per-term delays"}}}};
  report["sampled_spectral_radius"] =
      std::isfinite(predicted.spectral_radius) ? json(predicted.spectral_radius) : json(nullptr);
  report["network"] = NetworkReport(m, out, plant, coordinator);
  json communication = CommunicationReport(m, report["network"]["pairs"],
                                           plant ? static_cast<int64_t>(plant->steps) : 0);
  report["loop"]["measurement_messages_per_step"] = communication["measurement_messages_per_step"];
  communication.erase("measurement_messages_per_step");
  report["loop"]["communication"] = communication;
  report["loop"]["too_old"] = plant ? plant->commands.too_old : 0;
  // Realtime: steps begun late (a whole period: overruns; after their command deadline) and,
  // with the re-anchor policy, the wall time the schedule skipped (StepSchedule).
  report["loop"]["overruns"] = Known(plant, &PlantSummary::overruns);
  report["loop"]["schedule"] = plant && plant->schedule ? json(*plant->schedule) : json(nullptr);
  // Epochs: what the coordinator published, and when the plant saw them take effect.
  json epochs = json::array();
  if (plant) {
    const std::vector<GainEpochSummary> none;
    const std::vector<GainEpochSummary>& published = coordinator ? coordinator->epochs : none;
    for (const CommandEpochSummary& e : plant->commands.epochs) {
      json entry = e;
      for (const GainEpochSummary& c : published) {
        if (c.epoch != e.epoch) continue;
        entry["stations"] = c.stations;
        entry["reason"] = c.reason;
        entry["activation_step"] = c.activation_step;
      }
      epochs.push_back(std::move(entry));
    }
  }
  if (coordinator) report["coordinator"] = *coordinator;
  report["epochs"] = epochs;
  report["units"] = {
      {"time_s", "s"},
      {"energy", "J (thesis eq. 2.66: sum of omega_i^2 x_i^2 + x_i'^2 over the modes)"},
      {"frequency", "rad/s"},
      {"damping_ratio", "1"},
      {"latency_us", "microseconds"},
      {"rate_hz", "Hz"},
      {"steps", "periods of 1/rate_hz"},
      {"force", "N"},
      {"trajectory_csv",
       {{"step", "1"},
        {"time_s", "s"},
        {"energy", "J"},
        {"energy_J", "J"},
        {"x<i>_m_sqrt_kg", "m sqrt(kg) (modal displacement, mass-normalised shapes)"},
        {"v<i>_m_sqrt_kg_per_s", "m sqrt(kg)/s"},
        {"u<i>_N", "N (force at the i-th station)"}}}};
  return report;
}

std::string RunSummaryText(const json& report, const fs::path& report_path) {
  const json loop = report.value("loop", json::object());
  const json lat = loop.value("latency_us", json::object());
  const bool has_latency = lat.is_object() && lat.value("samples", json(1)).is_number() &&
                           lat.value("samples", json(1)).get<double>() > 0.0 &&
                           lat.value("p50", json()).is_number();
  auto count = [&loop](const char* key) {
    const json v = loop.value(key, json());
    return v.is_number() ? v.dump() : std::string("n/a");
  };
  std::string latency;
  if (has_latency) {
    latency = fmt::format("latency p50 {:.0f} us p99 {:.0f} us", lat["p50"].get<double>(),
                          lat.value("p99", json(0.0)).get<double>());
  } else {
    // No command reached the plant for its own step (a delay rule): say so, with the age.
    const json age = report.value("network", json::object()).value("command_age_steps", json());
    latency = age.is_object() && age.contains("p50")
                  ? fmt::format("latency n/a (commands {} steps old)", age["p50"].dump())
                  : std::string("latency n/a");
  }
  const json verdict = report.value("verdict", json::object());
  const json energy = report.value("energy", json::object());
  // Realtime: how many steps began late, and what the schedule skipped (loop.schedule).
  const json sched = loop.value("schedule", json());
  std::string schedule;
  if (sched.is_object()) {
    schedule = fmt::format("; steps behind schedule {} (after deadline {})",
                           sched.value("overruns", json(0)).dump(),
                           sched.value("after_deadline", json(0)).dump());
    if (sched.value("slips", 0) > 0) {
      schedule += fmt::format(", re-anchored {} times, {:.1f} ms skipped", sched.value("slips", 0),
                              sched.value("slipped_ms", 0.0));
    }
  }
  std::string out = fmt::format(
      "dofc testbed: {}: {} steps; energy {:.4g} -> {:.4g}\n  {}; late {} missing {}{}\n  "
      "report {}\n",
      verdict.value("observed", std::string("?")), count("steps"), energy.value("initial", 0.0),
      energy.value("final", 0.0), latency, count("late"), count("missing"), schedule,
      report_path.string());
  for (const auto& m : report.value("modes", json::array())) {
    const auto& measured = m.value("measured_damping_ratio", json());
    out += fmt::format(
        "  mode {}: {:.4f} rad/s, damping predicted {:.5f} measured {}\n", m.value("mode", 0),
        m.value("frequency", 0.0), m.value("predicted_damping_ratio", 0.0),
        measured.is_number()
            ? fmt::format("{:.5f}", measured.get<double>())
            : "n/a (" + m.value("measured_note", std::string("no measurement")) + ")");
  }
  return out;
}

TrajectoryDigest ReadRunTrajectory(const fs::path& out, const Progress& progress) {
  progress.Note("report: reading the trajectory");
  return TrajectoryDigest::Read((out / "trajectory.csv").string(), /*with_series=*/true);
}

void WriteRunHtml(const json& report, const std::optional<PlantSummary>& plant, const fs::path& out,
                  TrajectoryDigest t) {
  report::RunData d;
  d.report = report;
  d.plant = plant ? json(*plant) : json::object();
  // A long run's series are its bucket extremes (trajectory_digest.hpp).
  d.time_s = std::move(t.time_s);
  d.energy = std::move(t.energy_j);
  d.modal = std::move(t.modal);
  d.force = std::move(t.force);
  report::WriteHtmlReport(d, (out / "report.html").string());
}

}  // namespace dofc::nodes
