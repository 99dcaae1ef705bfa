#include "testbed/launcher.hpp"

#include <fmt/format.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>
#include <thread>

#include "design/sampled_data.hpp"
#include "testbed/node_common.hpp"
#include "testbed/process_group.hpp"
#include "testbed/run_model.hpp"

namespace dofc::nodes {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// A domain id and partition nobody else on this host uses now (two testbeds, or CI jobs, at
// once): the partition alone isolates, the domain spreads the port load.
std::pair<uint32_t, std::string> UniqueRunId() {
  std::random_device rd;
  std::mt19937_64 rng((static_cast<uint64_t>(rd()) << 32) ^ static_cast<uint64_t>(getpid()) ^
                      static_cast<uint64_t>(NowRealtimeNs()));
  const auto domain = static_cast<uint32_t>(1 + rng() % 200);
  return {domain, fmt::format("dofc-{}-{:08x}", getpid(), static_cast<uint32_t>(rng()))};
}

json Report(const RunModel& m, const fs::path& out, const ProcessGroup& group) {
  json report;
  report["scenario"] = m.problem.structure.name;
  report["stations"] = m.design.stations;
  const Trajectory t = Trajectory::ReadCsv((out / "trajectory.csv").string());
  const json plant = json::parse(std::ifstream(out / "plant.json"));
  // Predicted: the design engine's sampled-data loop at the run's rate (no network delay).
  const sim::DiscretePlant dp = m.MakePlant();
  const auto predicted = design::PredictSampledLoop(dp, m.design.gains, 0);
  std::vector<sim::Pole> reference;
  for (const auto& p : m.design.closed_loop.poles) {
    if (!p.real) reference.push_back({p.lambda, p.damping_ratio, p.frequency_rad_s});
  }
  const auto n = m.design.stations.size();
  const auto matched = design::MatchPoles(reference, predicted.poles, n);
  // Measured: least-squares one-step map of the recorded modal state, its eigenvalues.
  const Eigen::MatrixXd x = t.ModalStates();
  json modes = json::array();
  if (x.cols() > x.rows() + 1) {
    const auto measured = sim::IdentifyPoles(x, 1.0 / m.rate_hz);
    for (size_t i = 0; i < matched.size(); ++i) {
      const sim::Pole got = sim::NearestPole(measured, matched[i]);
      modes.push_back({{"mode", i + 1},
                       {"frequency", matched[i].frequency_rad_s},
                       {"predicted_damping_ratio", matched[i].damping_ratio},
                       {"measured_damping_ratio", got.damping_ratio},
                       {"measured_frequency", got.frequency_rad_s},
                       {"continuous_damping_ratio", reference[i].damping_ratio}});
    }
  }
  report["modes"] = modes;
  report["modes_method"] =
      "predicted: eigenvalues of the exact ZOH sampled loop at the run's rate; measured: "
      "eigenvalues of the least-squares one-step map x_{k+1} = F x_k of the recorded modal "
      "state (plant_state), matched to the predicted pole nearest in the s-plane";
  const size_t w = t.width();
  report["energy"] = {{"initial", t.count() > 0 ? t.rows[2] : 0.0},
                      {"final", t.count() > 0 ? t.rows[(t.count() - 1) * w + 2] : 0.0},
                      {"definition", "thesis eq. 2.66, sum over the simulated modes"}};
  report["loop"] = {{"mode", plant["mode"]},
                    {"rate_hz", plant["rate_hz"]},
                    {"steps", plant["steps"]},
                    {"latency_us", plant["latency_us"]},
                    {"latency_definition", "plant: sensor sample published -> command received"},
                    {"late", plant["late"]},
                    {"missing", plant["missing"]},
                    {"held", plant["held"]},
                    {"stale", plant["stale"]},
                    {"saturated", plant["saturated"]},
                    {"dds_sample_lost", plant["dds_sample_lost"]},
                    {"events", plant["events"]}};
  json nodes = json::array();
  for (const auto& c : group.children()) {
    nodes.push_back({{"name", c.name}, {"pid", c.pid}, {"exit_code", c.exit_code}});
  }
  report["nodes"] = nodes;
  report["certificate"] = {{"stable", m.design.certificate.stable},
                           {"theorem_2_1", m.design.certificate.theorem_2_1},
                           {"basis", m.design.certificate.basis}};
  report["sampled_spectral_radius"] = predicted.spectral_radius;
  return report;
}

std::atomic<int> g_signal{0};
void OnLauncherSignal(int sig) { g_signal.store(sig); }

}  // namespace

int RunTestbed(const LauncherOptions& o) {
  // Everything is validated before any process starts.
  const RunModel model = LoadRunModel(o.scenario, o.mode, o.rate_hz, o.duration_s);
  if (!model.design.certificate.stable) {
    std::cerr << "dofc testbed: error: the design's stability certificate does not hold ("
              << model.design.certificate.basis << "); not starting\n";
    return 3;
  }
  const fs::path out = o.out_dir.empty() ? fs::path(fmt::format("testbed-{}", NowRealtimeNs()))
                                         : fs::path(o.out_dir);
  fs::create_directories(out);
  const fs::path scenario = out / "scenario.pbtxt";
  if (o.scenario.empty()) {
    std::ofstream(scenario) << scenario::DefaultScenarioText();
  } else {
    fs::copy_file(o.scenario, scenario, fs::copy_options::overwrite_existing);
  }
  // Matrix Market paths are relative to the original scenario: run from its copy only when
  // self-contained; otherwise point the nodes at the original.
  const std::string scenario_arg =
      o.scenario.empty() ? scenario.string() : fs::absolute(o.scenario).string();
  const auto [domain, partition] = UniqueRunId();
  const std::string mode = model.mode == ClockMode::kRealtime ? "realtime" : "lockstep";
  json run = {{"domain", domain}, {"partition", partition}, {"mode", mode},
              {"rate_hz", model.rate_hz}, {"duration_s", model.duration_s},
              {"scenario", scenario_arg}};
  std::ofstream(out / "run.json") << run.dump(2) << '\n';

  struct sigaction sa {};
  sa.sa_handler = OnLauncherSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  const std::vector<std::string> join = {"--domain", std::to_string(domain), "--partition",
                                         partition};
  auto args = [&](std::vector<std::string> a) {
    a.insert(a.begin(), o.self);
    a.insert(a.end(), join.begin(), join.end());
    return a;
  };
  ProcessGroup group;
  group.Spawn("coordinator", args({"coordinator", "--scenario", scenario_arg}),
              (out / "coordinator.log").string());
  for (int s : model.design.stations) {
    group.Spawn(fmt::format("sa-{}", s), args({"sa", "--station", std::to_string(s)}),
                (out / fmt::format("sa-{}.log", s)).string());
  }
  group.Spawn("plant",
              args({"plant", "--scenario", scenario_arg, "--mode", mode, "--rate",
                    fmt::format("{}", model.rate_hz), "--duration",
                    fmt::format("{}", model.duration_s), "--out", out.string(), "--watchdog",
                    fmt::format("{}", o.watchdog_s)}),
              (out / "plant.log").string());
  json pids = json::array();
  for (const auto& c : group.children()) pids.push_back({{"name", c.name}, {"pid", c.pid}});
  std::ofstream(out / "nodes.json") << pids.dump(2) << '\n';
  std::cerr << fmt::format("dofc testbed: {} {} Hz for {} s, {} processes, domain {} partition "
                           "{}, logs in {}\n",
                           mode, model.rate_hz, model.duration_s, group.children().size(), domain,
                           partition, out.string());
  // Wait for the plant; the others stop when it reports DONE.
  const double budget_s =
      90.0 + model.duration_s * (model.mode == ClockMode::kRealtime ? 2.0 : 50.0);
  const auto deadline =
      std::chrono::steady_clock::now() +
      std::chrono::duration_cast<std::chrono::steady_clock::duration>(
          std::chrono::duration<double>(budget_s));
  bool timed_out = false;
  while (true) {
    group.Poll();
    const auto* plant = const_cast<ProcessGroup&>(group).Find("plant");
    if (!plant->running()) break;
    if (g_signal.load() != 0) {
      std::cerr << "dofc testbed: interrupted; stopping all nodes\n";
      group.Stop(std::chrono::milliseconds(3000));
      return 130;
    }
    if (std::chrono::steady_clock::now() > deadline) {
      timed_out = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (timed_out) {
    std::cerr << fmt::format("dofc testbed: error: the plant did not finish within {:.0f} s; "
                             "stopping all nodes (see {}/plant.log)\n",
                             budget_s, out.string());
    group.Stop(std::chrono::milliseconds(3000));
    return 1;
  }
  // The pairs and the coordinator exit on the plant's DONE; give them a moment, then stop.
  if (!group.WaitAll(std::chrono::steady_clock::now() + std::chrono::seconds(5))) {
    group.Stop(std::chrono::milliseconds(2000));
  }
  const int plant_exit = group.Find("plant")->exit_code;
  if (plant_exit != 0 || !fs::exists(out / "trajectory.csv")) {
    std::cerr << fmt::format("dofc testbed: error: the plant exited with {} (see {}/plant.log)\n",
                             plant_exit, out.string());
    json failed = {{"nodes", json::array()}};
    for (const auto& c : group.children()) {
      failed["nodes"].push_back({{"name", c.name}, {"pid", c.pid}, {"exit_code", c.exit_code}});
    }
    std::ofstream(out / "report.json") << failed.dump(2) << '\n';
    return 1;
  }
  const json report = Report(model, out, group);
  std::ofstream(out / "report.json") << report.dump(2) << '\n';
  std::cout << fmt::format("dofc testbed: {} steps; energy {:.4g} -> {:.4g}; latency p50 {:.0f} us "
                           "p99 {:.0f} us; report {}\n",
                           report["loop"]["steps"].get<int64_t>(),
                           report["energy"]["initial"].get<double>(),
                           report["energy"]["final"].get<double>(),
                           report["loop"]["latency_us"]["p50"].get<double>(),
                           report["loop"]["latency_us"]["p99"].get<double>(),
                           (out / "report.json").string());
  for (const auto& m : report["modes"]) {
    std::cout << fmt::format("  mode {}: {:.4f} rad/s, damping predicted {:.5f} measured {:.5f}\n",
                             m["mode"].get<int>(), m["frequency"].get<double>(),
                             m["predicted_damping_ratio"].get<double>(),
                             m["measured_damping_ratio"].get<double>());
  }
  return 0;
}

int RunSimulate(const std::string& scenario, const std::string& out, double rate_hz,
                double duration_s) {
  const RunModel m = LoadRunModel(scenario, "lockstep", rate_hz, duration_s);
  std::unique_ptr<LivePlant> plant = m.MakeLivePlant();
  const auto n = static_cast<Eigen::Index>(m.design.stations.size());
  const Eigen::MatrixXd& c1 = m.design.gains.rate;
  const Eigen::MatrixXd& c2 = m.design.gains.displacement;
  Trajectory t;
  t.modes = plant->modes();
  t.pairs = n;
  const Eigen::VectorXd& omega = m.design.basis.omega_rad_s;
  Eigen::VectorXd rate(n), disp(n), u(n);
  for (int64_t k = 0; k < m.steps(); ++k) {
    plant->Outputs(rate, disp);
    sim::DofcCommand(c1, c2, rate, disp, u);
    t.Append(k, static_cast<double>(k) / m.rate_hz, omega, plant->ModalState(), u);
    plant->Step(u);
  }
  t.Append(m.steps(), static_cast<double>(m.steps()) / m.rate_hz, omega, plant->ModalState(),
           Eigen::VectorXd::Zero(n));
  t.WriteCsv(out);
  std::cout << fmt::format("dofc simulate: {} steps at {} Hz ({}) written to {}\n", m.steps(),
                           m.rate_hz, plant->integrator(), out);
  return 0;
}

}  // namespace dofc::nodes
