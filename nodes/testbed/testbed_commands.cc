#include "testbed/testbed_commands.hpp"

#include <unistd.h>

#include <climits>
#include <map>
#include <memory>
#include <string>

#include "model/input_checks.hpp"
#include "testbed/coordinator_node.hpp"
#include "testbed/launcher.hpp"
#include "testbed/plant_node.hpp"
#include "testbed/report_command.hpp"
#include "testbed/sa_node.hpp"
#include "testbed/sweep.hpp"

namespace dofc::nodes {
namespace {

std::string SelfPath() {
  char buf[PATH_MAX];
  const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
  return n > 0 ? std::string(buf, static_cast<size_t>(n)) : std::string("dofc");
}

// The run's flags, checked like the scenario's run { rate_hz duration_s } (one validator for
// both paths). Called from the `run` lambdas, so an InputError reaches main (exit 2); an option
// that was not given keeps its "scenario's" sentinel 0.
struct RunFlags {
  CLI::Option* rate = nullptr;
  CLI::Option* duration = nullptr;
  CLI::Option* watchdog = nullptr;
  CLI::Option* time_limit = nullptr;
  void Check(double rate_hz, double duration_s, double watchdog_s,
             double time_limit_s = 0.0) const {
    const model::Origin rate_origin{"Command line", "--rate"};
    const model::Origin duration_origin{"Command line", "--duration"};
    if (rate != nullptr && rate->count() > 0) model::CheckRateHz(rate_hz, rate_origin);
    if (duration != nullptr && duration->count() > 0) {
      model::CheckDurationS(duration_s, duration_origin);
    }
    if (watchdog != nullptr && watchdog->count() > 0) {
      model::CheckNonNegative(watchdog_s, {"Command line", "--watchdog"}, "s", 3600.0,
                              /*strict=*/true);
    }
    if (time_limit != nullptr && time_limit->count() > 0) {
      model::CheckNonNegative(time_limit_s, {"Command line", "--time-limit"}, "s", kMaxTimeLimitS,
                              /*strict=*/true);
    }
  }
  static constexpr double kMaxTimeLimitS = 30.0 * 86400.0;  // 30 days
};

RunFlags AddRunFlags(CLI::App* app, double& rate_hz, double& duration_s, const char* rate_help,
                     const char* duration_help) {
  RunFlags f;
  f.rate = app->add_option("--rate", rate_hz, rate_help);
  f.duration = app->add_option("--duration", duration_s, duration_help);
  return f;
}

}  // namespace

void AddTestbedCommands(CLI::App& app, std::function<int()>& run) {
  CLI::App* testbed = app.add_subcommand("testbed", "The distributed DOFC testbed");
  testbed->require_subcommand(1);
  auto lo = std::make_shared<LauncherOptions>();
  CLI::App* trun = testbed->add_subcommand(
      "run", "Launch plant, coordinator and one sa node per station as processes, run the closed "
             "loop over DDS, write report.json");
  trun->add_option("scenario", lo->scenario, "Scenario file (default: thesis Example 2.1)")
      ->check(CLI::ExistingFile);
  trun->add_option("--out", lo->out_dir,
                   "Output directory (report.json, report.html, logs, trajectory.csv; default "
                   "./testbed-<ns>, <ns> the start time in nanoseconds since 1970)");
  trun->add_option("--mode", lo->mode, "lockstep (deterministic) or realtime (wall clock)")
      ->check(CLI::IsMember({"lockstep", "realtime"}));
  RunFlags run_flags =
      AddRunFlags(trun, lo->rate_hz, lo->duration_s,
                  "Loop rate [Hz] (default: scenario's, else 100)",
                  "Simulated time [s] (default: scenario's)");
  run_flags.watchdog =
      trun->add_option("--watchdog", lo->watchdog_s,
                       "Actuator watchdog [s]: older commands mean zero force (default 0.5)");
  run_flags.time_limit = trun->add_option(
      "--time-limit", lo->time_limit_s,
      "Wall-clock limit on the run [s]: past it every node is stopped, report.json says how far "
      "it got, exit 1 (default: 90 + duration x 2 realtime, x 50 lockstep)");
  auto verbosity = std::make_shared<std::pair<bool, bool>>(false, false);
  trun->add_option("--hosts", lo->hosts,
                   "loopback (default) or netns: every node in its own network namespace and "
                   "address, multicast off (needs root)")
      ->check(CLI::IsMember({"loopback", "netns"}));
  trun->add_option("--domain", lo->domain_id, "DDS domain id (default: a random one)");
  trun->add_option("--secure", lo->secure_dir,
                   "Run with DDS Security: the material of 'dofc security init DIR'");
  trun->add_flag("--allow-unstable", lo->allow_unstable,
                 "Fly a design whose certificate fails (continuous, or the sampled loop at the "
                 "rate); the plant interlock stops a divergence (exit 4)");
  trun->add_option("--rt-priority", lo->rt_priority,
                   "SCHED_FIFO for the loop's critical threads only (the plant's and pairs' "
                   "receive threads at P + 1, the plant's loop thread at P); 0: off (default)")
      ->check(CLI::Range(0, 89));
  trun->add_option("--reaction", lo->reaction,
                   "How the plant and the pairs react to cycle data: listener (in Cyclone's "
                   "receive thread; default) or waitset (their own thread, woken per delivery)")
      ->check(CLI::IsMember({"listener", "waitset"}));
  trun->add_option("--schedule", lo->schedule,
                   "Realtime: a plant step a whole period late either lets the plant catch up "
                   "(catch-up: steps back to back, no command window, until on time; default) "
                   "or moves the schedule (re-anchor: the step is due now, the skipped time "
                   "counted in report.json loop.schedule)")
      ->check(CLI::IsMember({"catch-up", "re-anchor"}));
  trun->add_flag("--quiet,-q", verbosity->first, "No live status line");
  trun->add_flag("--verbose,-v", verbosity->second,
                 "Status line every second also when not on a terminal");
  trun->callback([&run, lo, verbosity, run_flags] {
    if (verbosity->first) lo->verbosity = Progress::Verbosity::kQuiet;
    if (verbosity->second) lo->verbosity = Progress::Verbosity::kVerbose;
    run = [lo, run_flags] {
      run_flags.Check(lo->rate_hz, lo->duration_s, lo->watchdog_s, lo->time_limit_s);
      lo->self = SelfPath();
      return RunTestbed(*lo);
    };
  });

  auto sw = std::make_shared<SweepOptions>();
  CLI::App* sweep = testbed->add_subcommand(
      "sweep", "Run the scenario over a grid of added delay x loss on one set of links and "
               "report measured damping per mode against the prediction");
  sweep->add_option("scenario", sw->base.scenario, "Scenario file (default: Example 2.1)")
      ->check(CLI::ExistingFile);
  sweep->add_option("--delay", sw->delay, "FROM:TO:STEP with unit ms or s, e.g. 0:40ms:5ms");
  sweep->add_option("--loss", sw->loss, "FROM:TO:STEP probabilities, e.g. 0:0.3:0.1");
  sweep->add_option("--from", sw->from, "Swept links: publishing node (default any)");
  sweep->add_option("--to", sw->to, "Swept links: subscribing node (default plant; \"\" = any)");
  sweep->add_option("--topic", sw->topic, "Swept links: topic (default any)");
  sweep->add_option("--out", sw->base.out_dir, "Root directory of the runs (default ./sweep)");
  sweep->add_option("--mode", sw->base.mode, "lockstep or realtime")
      ->check(CLI::IsMember({"lockstep", "realtime"}));
  const RunFlags sweep_flags = AddRunFlags(sweep, sw->base.rate_hz, sw->base.duration_s,
                                           "Loop rate [Hz]", "Simulated time per run [s]");
  sweep->callback([&run, sw, sweep_flags] {
    run = [sw, sweep_flags] {
      sweep_flags.Check(sw->base.rate_hz, sw->base.duration_s, sw->base.watchdog_s);
      sw->base.self = SelfPath();
      return RunSweep(*sw);
    };
  });

  auto so = std::make_shared<std::tuple<std::string, std::string, double, double>>();
  CLI::App* simulate = app.add_subcommand(
      "simulate", "Run the sampled-data DOFC loop offline (the reference of a lockstep run)");
  simulate->add_option("scenario", std::get<0>(*so), "Scenario file (default: Example 2.1)")
      ->check(CLI::ExistingFile);
  simulate->add_option("--out", std::get<1>(*so), "trajectory CSV to write")->required();
  const RunFlags simulate_flags = AddRunFlags(simulate, std::get<2>(*so), std::get<3>(*so),
                                              "Loop rate [Hz]", "Simulated time [s]");
  simulate->callback([&run, so, simulate_flags] {
    run = [so, simulate_flags] {
      simulate_flags.Check(std::get<2>(*so), std::get<3>(*so), 0.0);
      return RunSimulate(std::get<0>(*so), std::get<1>(*so), std::get<2>(*so), std::get<3>(*so));
    };
  });

  auto ro = std::make_shared<std::pair<std::string, bool>>();
  CLI::App* report = app.add_subcommand(
      "report",
      "Rebuild report.json and report.html of a testbed run directory from its streamed files "
      "(also after the launcher was killed: the verdict then says what is known)");
  report->add_option("dir", ro->first, "The run's directory (dofc testbed run --out DIR)")
      ->required()
      ->check(CLI::ExistingDirectory);
  report->add_flag("--quiet", ro->second, "No summary on stdout");
  report->callback([&run, ro] { run = [ro] { return RebuildReport(ro->first, ro->second); }; });

  auto po = std::make_shared<PlantNodeOptions>();
  CLI::App* plant = app.add_subcommand("plant", "The plant emulator node");
  AddJoinOptions(plant, po->join);
  plant->add_option("--scenario", po->scenario, "Scenario file (default: Example 2.1)");
  plant->add_option("--mode", po->mode, "lockstep or realtime")
      ->check(CLI::IsMember({"lockstep", "realtime"}));
  RunFlags plant_flags =
      AddRunFlags(plant, po->rate_hz, po->duration_s, "Loop rate [Hz]", "Simulated time [s]");
  plant->add_option("--out", po->out_dir, "Where trajectory.csv and plant.json go");
  plant_flags.watchdog = plant->add_option("--watchdog", po->watchdog_s, "Actuator watchdog [s]");
  CLI::Option* start_timeout =
      plant->add_option("--start-timeout", po->start_timeout_s, "Wait for the pairs [s]");
  plant->add_option("--max-age", po->max_age_steps,
                    "Data-age limit [steps]: older commands are not applied (default 100)")
      ->check(CLI::Range(0, 1000000));
  plant->add_option("--max-force", po->max_force_n,
                    "Command limit [N]: larger commands are refused (default 1e6; at least the "
                    "actuator saturation)")
      ->check(CLI::Range(1e-9, 1e300));
  plant->add_flag("--expect-recorder", po->expect_recorder,
                  "Wait for the recorder's READY before step 0");
  auto schedule = std::make_shared<std::string>(SchedulePolicyName(po->schedule));
  plant
      ->add_option("--schedule", *schedule,
                   "Realtime: after a step a whole period late, catch-up (default) or "
                   "re-anchor the schedule")
      ->check(CLI::IsMember({"catch-up", "re-anchor"}));
  plant->callback([&run, po, plant_flags, start_timeout, schedule] {
    po->schedule = *ParseSchedulePolicy(*schedule);  // checked by IsMember
    run = [po, plant_flags, start_timeout] {
      plant_flags.Check(po->rate_hz, po->duration_s, po->watchdog_s);
      if (start_timeout->count() > 0) {
        model::CheckNonNegative(po->start_timeout_s, {"Command line", "--start-timeout"}, "s",
                                86400.0, /*strict=*/true);
      }
      return RunPlantNode(*po);
    };
  });

  auto sa = std::make_shared<SaNodeOptions>();
  CLI::App* sap = app.add_subcommand("sa", "One collocated sensor/actuator pair node");
  AddJoinOptions(sap, sa->join);
  sap->add_option("--station", sa->station, "1-based DOF index of this pair")->required();
  CLI::Option* peer_deadline = sap->add_option(
      "--peer-deadline", sa->peer_deadline_s,
      "Wait for peers' measurements this long [s], then hold-last, then leave out");
  sap->add_option("--max-age", sa->max_age_steps,
                  "Data-age limit [steps]: older measurements are left out of u (default 100)")
      ->check(CLI::Range(0, 1000000));
  // The flag stores a bool; the help shows the words a user types, not the mapping.
  sap->add_option("--mode", sa->lockstep, "lockstep or realtime (default lockstep)")
      ->transform(CLI::CheckedTransformer(
                      std::map<std::string, bool>{{"lockstep", true}, {"realtime", false}})
                      .description(""))
      ->type_name("lockstep|realtime");
  sap->add_option("--out", sa->out_dir, "Directory for sa-<station>.json (counters)");
  sap->add_flag("--expect-recorder", sa->expect_recorder,
                "A recorder records the run: match its readers before READY");
  auto listen_text = std::make_shared<std::string>("all");
  sap->add_option("--listen-to", *listen_text,
                  "Stations whose measurements this pair subscribes to: comma-separated "
                  "(its neighbours in the communication graph), none, or all (default all)")
      ->type_name("STATIONS|none|all");
  sap->callback([&run, sa, peer_deadline, listen_text] {
    run = [sa, peer_deadline, listen_text] {
      sa->listen_to = ParseListenTo(*listen_text, sa->station);
      if (peer_deadline->count() > 0) {
        model::CheckNonNegative(sa->peer_deadline_s, {"Command line", "--peer-deadline"}, "s",
                                3600.0, /*strict=*/true);
      }
      return RunSaNode(*sa);
    };
  });

  auto co = std::make_shared<CoordinatorNodeOptions>();
  CLI::App* coord = app.add_subcommand("coordinator", "Designs and distributes the gain rows");
  AddJoinOptions(coord, co->join);
  coord->add_option("--scenario", co->scenario, "Scenario file (default: Example 2.1)");
  coord->add_option("--out", co->out_dir, "Directory for coordinator.json (epochs)");
  coord->add_flag("--allow-unstable", co->allow_unstable,
                  "Distribute gains whose certificate fails (testbed run --allow-unstable)");
  coord->add_option("--mode", co->mode, "lockstep or realtime (default: scenario's)")
      ->check(CLI::IsMember({"lockstep", "realtime"}));
  const RunFlags coord_flags =
      AddRunFlags(coord, co->rate_hz, co->duration_s, "Loop rate [Hz] (default: scenario's)",
                  "Simulated time [s] (default: scenario's)");
  coord->callback([&run, co, coord_flags] {
    run = [co, coord_flags] {
      coord_flags.Check(co->rate_hz, co->duration_s, 0.0);
      return RunCoordinatorNode(*co);
    };
  });
}

}  // namespace dofc::nodes
