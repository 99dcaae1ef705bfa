#include "testbed/launcher.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include "design/design_command.hpp"
#include "design/sampled_certificate.hpp"
#include "runtime/data_listener.hpp"
#include "testbed/launch_plan.hpp"
#include "testbed/node_common.hpp"
#include "testbed/output_estimate.hpp"
#include "testbed/progress.hpp"
#include "testbed/run_hosts.hpp"
#include "testbed/run_model.hpp"
#include "testbed/run_reporter.hpp"
#include "testbed/run_supervisor.hpp"
#include "transport/run_key.hpp"

namespace dofc::nodes {
namespace {

namespace fs = std::filesystem;

using nlohmann::json;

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

// Set by SIGINT/SIGTERM (the signal's number): the supervisor stops the nodes, and the report
// checks it between its phases.
std::atomic<int> g_signal{0};
void OnLauncherSignal(int sig) { g_signal.store(sig); }

// Whether the design may fly: its stability certificate holds, and so does the loop that
// flies (at the rate, without the injected delays: users run past the delay margin on
// purpose, so delays only make the prediction say "unstable"; a loop that is unstable at the
// rate by itself is refused); or --allow-unstable. Says on stderr what does not hold.
bool CertifiedOrAllowed(const LauncherOptions& o, const RunModel& model) {
  if (!model.design.certificate.stable) {
    std::cerr << "dofc testbed: error: the design's stability certificate does not hold ("
              << model.design.certificate.basis << "); "
              << (o.allow_unstable ? "flying it anyway (--allow-unstable)\n"
                                   : "not starting (--allow-unstable flies it anyway)\n");
    if (!o.allow_unstable) return false;
  }
  design::SampledLoopSpec spec;
  spec.rate_hz = model.rate_hz;
  spec.max_data_age_s = model.network.max_data_age_s;
  const design::SampledCertificate c =
      design::CertifySampledLoop(model.problem, model.design, spec, /*search_fixes=*/true);
  if (!c.stable) {
    std::cerr << "dofc testbed: error: not certified: " << design::SampledFailureText(c) << "; "
              << (o.allow_unstable ? "flying it anyway (--allow-unstable)\n"
                                   : "not starting (--allow-unstable flies it anyway)\n");
    if (!o.allow_unstable) return false;
  }
  return true;
}

// run.json (what the run is, for `dofc record --join` and the tools) and the run's key.
// Returns the hosts' description (RunHosts::Describe) for the report.
json WriteRunFiles(const LauncherOptions& o, const RunModel& model, const LaunchPlan& launch,
                   const RunHosts& hosts) {
  json run = {{"domain", launch.domain},
              {"partition", launch.partition},
              {"mode", launch.mode},
              {"rate_hz", model.rate_hz},
              {"duration_s", model.duration_s},
              {"scenario", launch.scenario_arg},
              {"reaction", runtime::DataListener::Name(launch.reaction)},
              {"hosts", o.hosts},
              {"secure", hosts.secure()}};
  const json described = hosts.Describe(launch.out.string());
  if (hosts.netns()) run["netns"] = described;
  run["expected_output"] = EstimateOutputs(model, launch.recording);
  std::ofstream(launch.out / "run.json") << run.dump(2) << '\n';
  // The run's key (RunMembership), fresh for every run: every node it spawns inherits it and
  // stamps its writers with it; the nodes' readers admit only writers that carry it, so a
  // writer first on a link (an intruder, a stale node of an earlier run, another testbed in the
  // same partition) is refused rather than pinned. Out of band: the environment, and run.key
  // (0600) for a tool that joins the run deliberately (DOFC_RUN_KEY=$(cat run.key)).
  const std::string run_key = transport::NewRunKey();
  WriteRunKeyFile(launch.out / "run.key", run_key);
  setenv(transport::kRunKeyVariable, run_key.c_str(), 1);
  return described;
}

}  // namespace

double DefaultTimeLimitS(double duration_s, bool realtime) {
  return 90.0 + duration_s * (realtime ? 2.0 : 50.0);
}

int RunTestbed(const LauncherOptions& o) {
  // Everything is validated before any process starts.
  const RunModel model = LoadRunModel(o.scenario, o.mode, o.rate_hz, o.duration_s);
  if (!CertifiedOrAllowed(o, model)) return kExitNotCertified;
  const LaunchPlan launch = PrepareLaunch(o, model);
  // Hosts before processes: the process group is destroyed (children killed) first.
  const RunHosts hosts(o.hosts, o.secure_dir, launch.node_names);
  const json described = WriteRunFiles(o, model, launch, hosts);
  InstallSignalHandler(OnLauncherSignal, {SIGINT, SIGTERM});
  RunSupervisor supervisor(o, model, launch, hosts, g_signal);
  supervisor.Spawn();
  Progress progress(stderr, o.verbosity,
                    o.label.empty() ? model.problem.structure.name : o.label, model.steps(),
                    model.rate_hz);
  const RunSupervisor::End end = supervisor.Watch(progress);
  supervisor.StopTheRest();
  RunReporter reporter(o, model, launch, hosts, described, g_signal);
  return reporter.Report(supervisor, end, progress);
}

}  // namespace dofc::nodes
