#include "testbed/launcher.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <thread>

#include "design/design_command.hpp"
#include "design/sampled_certificate.hpp"
#include "design/sampled_data.hpp"
#include "model/input_error.hpp"
#include "recorder/recorder_launch.hpp"
#include "runtime/data_listener.hpp"
#include "runtime/realtime_priority.hpp"
#include "testbed/crash_schedule.hpp"
#include "testbed/link_cut_schedule.hpp"
#include "testbed/node_common.hpp"
#include "testbed/node_summaries.hpp"
#include "testbed/output_estimate.hpp"
#include "testbed/process_group.hpp"
#include "testbed/run_analysis.hpp"
#include "testbed/run_hosts.hpp"
#include "testbed/run_model.hpp"
#include "testbed/run_report.hpp"
#include "transport/endpoint.hpp"
#include "transport/node_names.hpp"
#include "transport/refusal_log.hpp"  // PublicationMatched
#include "transport/run_key.hpp"
#include "transport/run_membership.hpp"
#include "transport/status_validator.hpp"
#include "transport/topics.hpp"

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

// Writes the run's key to `path`, readable by this user only (created 0600, never wider).
// @throws std::runtime_error naming the file and the error.
void WriteRunKeyFile(const fs::path& path, const std::string& key) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (fd < 0 || ::fchmod(fd, 0600) != 0) {
    const std::string why = std::strerror(errno);
    if (fd >= 0) ::close(fd);
    throw std::runtime_error(
        fmt::format("dofc testbed run: cannot write {}: {}", path.string(), why));
  }
  const std::string line = key + "\n";
  const ssize_t n = ::write(fd, line.data(), line.size());
  const int err = errno;
  ::close(fd);
  if (n != static_cast<ssize_t>(line.size())) {
    throw std::runtime_error(fmt::format("dofc testbed run: cannot write {}: {}", path.string(),
                                         std::strerror(n < 0 ? err : EIO)));
  }
}

// Checks the signal flag between the report's phases.
std::atomic<int> g_signal{0};
void OnLauncherSignal(int sig) { g_signal.store(sig); }
int InterruptExit() { return g_signal.load() == SIGTERM ? kExitSigterm : kExitSigint; }

// The node processes that died on their own with a non-zero exit code, and were neither killed
// by the scenario's crash schedule (the first c processes of a node with c planned crashes)
// nor stopped by the launcher after the run (`stopped`: their pids).
std::vector<ProcessGroup::Child> UnplannedDeaths(const ProcessGroup& group,
                                                 const json& crash_events,
                                                 const std::vector<pid_t>& stopped) {
  std::map<std::string, int> planned;
  for (const auto& e : crash_events) {
    if (e.value("event", "") == "crash" && e.value("sent", false)) ++planned[e["node"]];
  }
  std::vector<ProcessGroup::Child> deaths;
  for (const auto& c : group.children()) {
    if (planned[c.name]-- > 0) continue;
    if (c.exit_code <= 0) continue;
    if (std::find(stopped.begin(), stopped.end(), c.pid) != stopped.end()) continue;
    deaths.push_back(c);
  }
  return deaths;
}

}  // namespace

int RunTestbed(const LauncherOptions& o) {
  // Everything is validated before any process starts.
  const RunModel model = LoadRunModel(o.scenario, o.mode, o.rate_hz, o.duration_s);
  if (!model.design.certificate.stable) {
    std::cerr << "dofc testbed: error: the design's stability certificate does not hold ("
              << model.design.certificate.basis << "); "
              << (o.allow_unstable ? "flying it anyway (--allow-unstable)\n"
                                   : "not starting (--allow-unstable flies it anyway)\n");
    if (!o.allow_unstable) return kExitNotCertified;
  }
  // The loop that flies, without the injected delays: users run past the delay margin on
  // purpose, so delays only make the prediction say "unstable"; a loop that is unstable at the
  // rate by itself is refused.
  {
    design::SampledLoopSpec spec;
    spec.rate_hz = model.rate_hz;
    spec.max_data_age_s = model.network.max_data_age_s;
    const design::SampledCertificate c =
        design::CertifySampledLoop(model.problem, model.design, spec, /*search_fixes=*/true);
    if (!c.stable) {
      std::cerr << "dofc testbed: error: not certified: " << design::SampledFailureText(c) << "; "
                << (o.allow_unstable ? "flying it anyway (--allow-unstable)\n"
                                     : "not starting (--allow-unstable flies it anyway)\n");
      if (!o.allow_unstable) return kExitNotCertified;
    }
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
  transport::FaultPlan plan = model.network.plan;
  plan.rules.insert(plan.rules.end(), o.extra_rules.begin(), o.extra_rules.end());
  try {
    transport::ValidateFaultPlan(plan);
  } catch (const std::invalid_argument& e) {
    throw model::InputError(e.what());
  }
  const fs::path faults = out / "faults.json";
  if (!plan.empty()) std::ofstream(faults) << transport::FaultPlanToJson(plan).dump(2) << '\n';
  // The prediction with the plan's constant delays (loss and jitter are not in it), once.
  const Eigen::MatrixXi delays = LoopDelays(plan, model.design.stations, /*ignore_random=*/true);
  const design::SampledPrediction predicted = design::PredictSampledLoop(
      model.MakePlant(), model.design.gains, delays, model.max_age_steps());
  if (!predicted.stable() && predicted.delay_steps > 0) {
    std::cerr << fmt::format(
        "dofc testbed: note: with the injected delays (up to {} periods) the sampled loop is "
        "predicted unstable (spectral radius {:.4g}); the plant interlock will stop a "
        "divergence\n",
        predicted.delay_steps, predicted.spectral_radius);
  }
  auto [domain, partition] = UniqueRunId();
  if (o.domain_id >= 0) {
    if (o.domain_id > static_cast<int>(transport::kMaxDomainId)) {
      throw model::InputError(fmt::format("dofc testbed run --domain {}: expected 0..{}",
                                          o.domain_id, transport::kMaxDomainId));
    }
    domain = static_cast<uint32_t>(o.domain_id);
  }
  const std::string mode = model.mode == ClockMode::kRealtime ? "realtime" : "lockstep";
  // Inherited by every node; only the plant and the pairs act on it.
  if (o.rt_priority > 0) {
    setenv(runtime::RealtimePriority::kVariable, std::to_string(o.rt_priority).c_str(), 1);
  } else {
    unsetenv(runtime::RealtimePriority::kVariable);
  }
  if (!o.reaction.empty()) setenv(runtime::DataListener::kVariable, o.reaction.c_str(), 1);
  // Refused here, before any process starts, rather than by every node.
  const runtime::DataListener::Reaction reaction = [] {
    try {
      return runtime::DataListener::FromEnvironment();
    } catch (const std::invalid_argument& e) {
      throw model::InputError(fmt::format(
          "dofc testbed run: {}; unset it, or choose with --reaction listener|waitset", e.what()));
    }
  }();
  // The recorder first (nodes/recorder/recorder_launch.hpp); the plant waits for its READY.
  const recorder::RecorderLaunchConfig recording =
      recorder::RecorderConfigFrom(scenario::LoadScenario(scenario.string()).proto().recording());
  std::vector<std::string> node_names;
  if (!recording.disabled) node_names.push_back(transport::kRecorderNode);
  node_names.push_back(transport::kCoordinatorNode);
  for (int s : model.design.stations) node_names.push_back(transport::PairNodeName(s));
  node_names.push_back(transport::kPlantNode);
  if (o.hosts != "netns" && !model.network.link_cuts.empty()) {
    throw model::InputError(fmt::format(
        "{}: network.link_cut cuts a physical link, which needs 'dofc testbed run --hosts "
        "netns'; on loopback use a network.partition (the same cut by the fault injector)",
        model.network.link_cuts.front().origin));
  }
  // Hosts before processes: the process group is destroyed (children killed) first.
  const RunHosts hosts(o.hosts, o.secure_dir, node_names);
  json run = {{"domain", domain},
              {"partition", partition},
              {"mode", mode},
              {"rate_hz", model.rate_hz},
              {"duration_s", model.duration_s},
              {"scenario", scenario_arg},
              {"reaction", runtime::DataListener::Name(reaction)},
              {"hosts", o.hosts},
              {"secure", hosts.secure()}};
  const json described = hosts.Describe(out.string());
  if (hosts.netns()) run["netns"] = described;
  run["expected_output"] = EstimateOutputs(model, recording);
  std::ofstream(out / "run.json") << run.dump(2) << '\n';
  // The run's key (RunMembership), fresh for every run: every node it spawns inherits it and
  // stamps its writers with it; the nodes' readers admit only writers that carry it, so a
  // writer first on a link (an intruder, a stale node of an earlier run, another testbed in the
  // same partition) is refused rather than pinned. Out of band: the environment, and run.key
  // (0600) for a tool that joins the run deliberately (DOFC_RUN_KEY=$(cat run.key)).
  const std::string run_key = transport::NewRunKey();
  WriteRunKeyFile(out / "run.key", run_key);
  setenv(transport::kRunKeyVariable, run_key.c_str(), 1);

  struct sigaction sa {};
  sa.sa_handler = OnLauncherSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  std::vector<std::string> join = {"--domain", std::to_string(domain), "--partition",
                                   partition};
  if (model.network.xmit_loss > 0.0) {
    join.insert(join.end(), {"--xmit-loss", fmt::format("{}", model.network.xmit_loss)});
  }
  // Per node: security material, and its own address and the unicast peers in netns mode.
  auto join_of = [&](const std::string& name) { return hosts.JoinFlags(join, name); };
  std::vector<std::string> loop_flags = {"--max-age", std::to_string(model.max_age_steps())};
  if (!plan.empty()) loop_flags.insert(loop_flags.end(), {"--faults", faults.string()});
  auto args = [&](const std::string& node, std::vector<std::string> a) {
    a.insert(a.begin(), o.self);
    const auto j = join_of(node);
    a.insert(a.end(), j.begin(), j.end());
    return a;
  };
  ProcessGroup group;
  hosts.Configure(group);
  std::map<std::string, std::vector<std::string>> argv_of;  // for restarts
  auto spawn = [&](const std::string& name, std::vector<std::string> argv) {
    argv_of[name] = argv;
    group.Spawn(name, argv, (out / (name + ".log")).string());
  };
  auto with = [](std::vector<std::string> a, const std::vector<std::string>& b) {
    a.insert(a.end(), b.begin(), b.end());
    return a;
  };
  const bool recorder_on = recorder::SpawnRecorder(group, o.self, out.string(),
                                                   recording.disabled ? join : join_of(transport::kRecorderNode),
                                                   model.design.stations.size(), recording);
  // The run's resolved mode, rate and duration, as the plant gets them (flags win over the
  // scenario in every node).
  std::vector<std::string> coordinator_argv = {
      "coordinator", "--scenario", scenario_arg, "--out", out.string(), "--mode", mode,
      "--rate", fmt::format("{}", model.rate_hz), "--duration",
      fmt::format("{}", model.duration_s)};
  if (o.allow_unstable) coordinator_argv.push_back("--allow-unstable");
  spawn(transport::kCoordinatorNode, args(transport::kCoordinatorNode, coordinator_argv));
  // Realtime pairs wait for peers at most 40 % of a period; lockstep ones wait on arrivals.
  const double peer_deadline_s =
      model.mode == ClockMode::kRealtime ? std::max(0.4 / model.rate_hz, 0.0005) : 0.2;
  // Each pair subscribes to its neighbours in the design's communication graph only.
  for (int s : model.design.stations) {
    const std::string name = transport::PairNodeName(s);
    const std::vector<int> listen = model.ListenTo(s);
    spawn(name,
          args(name,
               with({"sa", "--station", std::to_string(s), "--mode", mode, "--out", out.string(),
                     "--peer-deadline", fmt::format("{}", peer_deadline_s), "--listen-to",
                     listen.empty() ? std::string("none")
                                    : fmt::format("{}", fmt::join(listen, ","))},
                    with(loop_flags, recorder_on ? std::vector<std::string>{"--expect-recorder"}
                                                 : std::vector<std::string>{}))));
  }
  spawn(transport::kPlantNode,
        args(transport::kPlantNode,
             with({"plant", "--scenario", scenario_arg, "--mode", mode, "--rate",
                   fmt::format("{}", model.rate_hz), "--duration",
                   fmt::format("{}", model.duration_s), "--out", out.string(), "--watchdog",
                   fmt::format("{}", o.watchdog_s)},
                  with(with(loop_flags, recorder_on ? std::vector<std::string>{"--expect-recorder"}
                                                    : std::vector<std::string>{}),
                       o.schedule.empty() ? std::vector<std::string>{}
                                          : std::vector<std::string>{"--schedule", o.schedule}))));
  json pids = json::array();
  for (const auto& c : group.children()) pids.push_back({{"name", c.name}, {"pid", c.pid}});
  std::ofstream(out / "nodes.json") << pids.dump(2) << '\n';
  std::cerr << fmt::format(
      "dofc testbed: {} {} Hz for {} s, {} processes{}{}, domain {} "
      "partition {}, logs in {}\n",
      mode, model.rate_hz, model.duration_s, group.children().size(),
      hosts.netns() ? fmt::format(" in network namespaces on {} ({}/26)", hosts.hosts()->Bridge(),
                                  hosts.hosts()->BridgeAddress())
                    : "",
      hosts.secure() ? ", DDS Security on" : "", domain, partition, out.string());
  // Wait for the plant; the others stop when it reports DONE.
  const double budget_s =
      90.0 + model.duration_s * (model.mode == ClockMode::kRealtime ? 2.0 : 50.0);
  const auto deadline =
      std::chrono::steady_clock::now() +
      std::chrono::duration_cast<std::chrono::steady_clock::duration>(
          std::chrono::duration<double>(budget_s));
  bool timed_out = false;
  // The crash schedule follows the plant's step through its status samples.
  CrashSchedule crashes(model.network.crashes, model.rate_hz);
  std::unique_ptr<transport::Participant> watcher;
  std::unique_ptr<transport::Reader<dofc_wire_NodeStatus>> plant_status;
  std::unique_ptr<transport::RunMembership> status_members;
  std::unique_ptr<transport::StatusValidator> status_check;
  bool warned_refusal = false;  // a refused plant status is reported once
  Progress progress(stderr, o.verbosity,
                    o.label.empty() ? model.problem.structure.name : o.label, model.steps(),
                    model.rate_hz);
  LinkCutSchedule cuts(model.network.link_cuts, model.rate_hz);
  if (!crashes.empty() || !cuts.empty() || o.verbosity != Progress::Verbosity::kQuiet) {
    JoinOptions jo;
    jo.domain_id = domain;
    jo.partition = partition;
    hosts.ConfigureLauncher(jo);
    watcher = std::make_unique<transport::Participant>(jo.transport(transport::kLauncherNode));
    // A deeper history than the writers' 1 per node name (StatusReaderQos): it takes
    // everything at each poll.
    plant_status = std::make_unique<transport::Reader<dofc_wire_NodeStatus>>(*watcher);
    status_members = std::make_unique<transport::RunMembership>(
        transport::RunMembership::ForReader(plant_status->handle(), MembershipKey(*watcher)));
    status_check = std::make_unique<transport::StatusValidator>(
        [reader = plant_status->handle()](dds_instance_handle_t w) {
          return transport::PublicationMatched(reader, w);
        });
  }
  std::vector<std::pair<dofc_wire_NodeStatus, dds_sample_info_t>> statuses;
  int64_t plant_step = -1;
  bool interrupted = false;
  while (true) {
    group.Poll();
    if (plant_status) {
      plant_status->TakeWithInfo(statuses, 64);
      for (const auto& [st, info] : statuses) {
        // Only the run's own plant drives crashes, cuts and progress: a writer of the run
        // (RunMembership) whose sample passes the status checks (StatusValidator: the name's
        // pinned writer; finite, non-negative progress).
        if (status_members->Check(info.publication_handle) != transport::RefusalReason::kAccepted) {
          continue;
        }
        if (!info.valid_data) {
          if (info.instance_state != DDS_IST_ALIVE) {
            status_check->NotAlive(st, info.publication_handle);
          }
          continue;
        }
        const std::string name(st.name, strnlen(st.name, sizeof st.name));
        const transport::RefusalReason why = status_check->Check(st, info.publication_handle);
        if (why != transport::RefusalReason::kAccepted) {
          if (name == transport::kPlantNode && !warned_refusal) {
            warned_refusal = true;
            std::cerr << fmt::format(
                "dofc testbed: warning: refused a {} sample of '{}' ({}); refused samples "
                "drive neither the progress line nor the crash and link-cut schedules\n",
                transport::kStatusTopic, name, transport::ReasonName(why));
          }
          continue;
        }
        if (name == transport::kPlantNode && st.state == dofc_wire_NODE_RUNNING) {
          plant_step = std::max<int64_t>(plant_step, st.step);
          // The loop's statuses carry the live figures (not the start one: steps == 0).
          if (st.progress.steps > 0) progress.Update(st.step, st.epoch, st.progress);
        }
      }
      if (plant_step >= 0 && !crashes.empty()) {
        crashes.Advance(plant_step, group, [&](const std::string& name) {
          group.Spawn(name, argv_of.at(name), (out / (name + ".log")).string());
        });
      }
      if (plant_step >= 0 && hosts.netns()) cuts.Advance(plant_step, *hosts.hosts());
    }
    const auto* plant = const_cast<ProcessGroup&>(group).Find(transport::kPlantNode);
    if (!plant->running()) break;
    if (g_signal.load() != 0) {
      // The plant ends its loop on SIGTERM and writes what it has; the report follows.
      std::cerr << "dofc testbed: interrupted; stopping all nodes\n";
      group.Stop(std::chrono::milliseconds(3000));
      interrupted = true;
      break;
    }
    if (std::chrono::steady_clock::now() > deadline) {
      timed_out = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(plant_status ? 2 : 20));
  }
  if (timed_out) {
    std::cerr << fmt::format("dofc testbed: error: the plant did not finish within {:.0f} s; "
                             "stopping all nodes (see {}/plant.log)\n",
                             budget_s, out.string());
    group.Stop(std::chrono::milliseconds(3000));
    return 1;
  }
  // The pairs and the coordinator exit on the plant's DONE; give them a moment, then stop.
  std::vector<pid_t> stopped;
  if (!group.WaitAll(std::chrono::steady_clock::now() + std::chrono::seconds(5))) {
    for (const auto& c : group.children()) {
      if (c.running()) stopped.push_back(c.pid);
    }
    group.Stop(std::chrono::milliseconds(2000));
  }
  const int plant_exit = group.Find(transport::kPlantNode)->exit_code;
  const fs::path plant_json = out / transport::SummaryFileName(transport::kPlantNode);
  const bool outputs = fs::exists(out / "trajectory.csv") && fs::exists(plant_json);
  // plant.json read once, for what follows, the report and report.html.
  std::optional<PlantSummary> plant;
  std::string plant_damage;
  if (outputs) {
    try {
      plant = ReadPlantSummary(plant_json);
    } catch (const SummaryError& e) {
      plant_damage = e.what();
    }
  }
  // A plant stopped by a full disk wrote its outputs (whole rows): report what is there.
  const bool disk_full = plant && plant->stop_reason.has_value();
  if (!outputs ||
      (!interrupted && !disk_full && plant_exit != kExitOk && plant_exit != kExitInterlocked)) {
    std::cerr << fmt::format("dofc testbed: error: the plant exited with {} (see {}/plant.log)\n",
                             plant_exit, out.string());
    json failed = {{"nodes", json::array()}};
    for (const auto& c : group.children()) {
      failed["nodes"].push_back({{"name", c.name}, {"pid", c.pid}, {"exit_code", c.exit_code}});
    }
    Verdict v;
    v.predicted_stable = model.design.certificate.stable && predicted.stable();
    v.observed = interrupted ? "interrupted" : "not_started";
    v.reason = interrupted ? "interrupted before the plant wrote its outputs"
                           : fmt::format("the plant exited with {} without its outputs",
                                         plant_exit);
    failed["verdict"] = v.ToJson();
    std::ofstream(out / "report.json") << failed.dump(2) << '\n';
    return interrupted ? InterruptExit() : kExitFailure;
  }
  // Outputs, but a damaged plant.json: nothing to report from.
  if (!plant) throw SummaryError(plant_damage);
  progress.Finish(model.steps());
  json nodes = json::array();
  for (const auto& c : group.children()) {
    nodes.push_back({{"name", c.name}, {"pid", c.pid}, {"exit_code", c.exit_code}});
  }
  TrajectoryDigest trajectory = ReadRunTrajectory(out, progress);
  json report = RunReport(model, out, plant, trajectory, nodes, plan, predicted, delays,
                          interrupted, progress, g_signal);
  report["recording"] = recorder::RecordingReport(out.string(), recording);
  report["faults"] = crashes.events();
  for (const auto& e : cuts.events()) report["faults"].push_back(e);
  report["hosts"] = hosts.Report(described);
  report["secure"] = hosts.secure();
  report["security"] = {{"enabled", hosts.secure()},
                        {"participants", plant->security},
                        {"command_authority", plant->command_authority}};
  report["design"] = {{"added_damping", model.problem.added_damping},
                      {"rate_diag", model.problem.rate_diag},
                      {"displacement_diag", model.problem.displacement_diag}};
  json windows = json::array();
  for (const auto& r : plan.rules) {
    if (r.start_s > 0 || std::isfinite(r.end_s)) {
      windows.push_back({{"what", fmt::format("rule {}", r.origin)},
                         {"start_s", r.start_s},
                         {"end_s", std::isfinite(r.end_s) ? json(r.end_s) : json(nullptr)}});
    }
  }
  for (const auto& p : plan.partitions) {
    windows.push_back({{"what", fmt::format("partition {}", fmt::join(p.nodes, ","))},
                       {"start_s", p.start_s},
                       {"end_s", p.end_s}});
  }
  report["fault_windows"] = windows;
  report["html"] = (out / "report.html").string();
  // The plant's interlock exit (4) is the verdict's business; an interrupted run stopped all.
  std::vector<ProcessGroup::Child> deaths;
  if (!interrupted) {
    for (const auto& c : UnplannedDeaths(group, crashes.events(), stopped)) {
      const bool plant_stop =
          c.name == transport::kPlantNode && (c.exit_code == kExitInterlocked || disk_full);
      if (!plant_stop) deaths.push_back(c);
    }
  }
  report["unplanned_exits"] = json::array();
  for (const auto& c : deaths) {
    report["unplanned_exits"].push_back({{"name", c.name}, {"pid", c.pid}, {"exit_code", c.exit_code}});
  }
  std::ofstream(out / "report.json") << report.dump(2) << '\n';
  if (!interrupted) progress.Note("report: writing report.html");
  WriteRunHtml(report, plant, out, std::move(trajectory));
  const json& verdict = report["verdict"];
  int exit_code = disk_full                                             ? kExitFailure
                  : interrupted || verdict["observed"] == "interrupted" ? InterruptExit()
                  : verdict["observed"] == "diverged" || verdict["observed"] == "interlocked"
                      ? kExitInterlocked
                      : kExitOk;
  if (exit_code != kExitOk) {
    std::cerr << fmt::format("dofc testbed: {}: {} (exit {})\n",
                             verdict["observed"].get<std::string>(),
                             verdict["reason"].get<std::string>(), exit_code);
  }
  for (const auto& c : deaths) {
    std::cerr << fmt::format("dofc testbed: error: {} (pid {}) exited with {} and no crash rule "
                             "planned it (see {}/{}.log)\n",
                             c.name, c.pid, c.exit_code, out.string(), c.name);
  }
  // A node's unplanned death fails the run (1) unless the verdict already does (4, 130, 143).
  if (!deaths.empty() && exit_code == kExitOk) exit_code = kExitFailure;
  if (o.quiet) return exit_code;
  std::cout << RunSummaryText(report, out / "report.json");
  return exit_code;
}

}  // namespace dofc::nodes
