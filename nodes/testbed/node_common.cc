#include "testbed/node_common.hpp"

#include <fmt/format.h>
#include <signal.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <ctime>
#include <optional>
#include <stdexcept>

#include "model/input_error.hpp"
#include "runtime/realtime_priority.hpp"
#include "transport/node_names.hpp"
#include "transport/run_key.hpp"
#include "transport/topics.hpp"

namespace dofc::nodes {

bool NeedsRunKey(const std::string& node) {
  return node == transport::kPlantNode || node == transport::kCoordinatorNode ||
         node.rfind(transport::kPairNodePrefix, 0) == 0;
}

transport::TransportOptions JoinOptions::transport(const std::string& self) const {
  transport::TransportOptions t;
  t.domain_id = domain_id;
  t.partition = partition;
  t.loopback = !all_interfaces && interface_address.empty();
  if (!interface_address.empty()) {
    t.config_xml = transport::HostConfigXml(interface_address, peers);
  }
  // Opt-in real-time receive threads, for the loop's nodes only (the plant and the pairs):
  // the coordinator and the recorder stay off the critical path.
  if (self == transport::kPlantNode || self.rfind(transport::kPairNodePrefix, 0) == 0) {
    static const runtime::RealtimePriority rt = runtime::RealtimePriority::FromEnvironment();
    if (rt.priority > 0 && !rt.permitted) {
      static bool warned = false;
      if (!warned) {
        warned = true;
        std::fprintf(stderr, "dofc %s: warning: %s; running without real-time priority\n",
                     self.c_str(), rt.why.c_str());
      }
    }
    const std::string threads = rt.CycloneThreadsXml();
    if (!threads.empty()) {
      if (!t.config_xml.empty()) t.config_xml += ',';
      t.config_xml += threads;
    }
  }
  if (xmit_loss > 0.0) {
    // Cyclone's own test knob: drops this fraction of every outgoing packet (per mille).
    if (!t.config_xml.empty()) t.config_xml += ',';
    t.config_xml +=
        fmt::format("<Internal><Test><XmitLossiness>{}</XmitLossiness></Test></Internal>",
                    static_cast<int>(std::lround(xmit_loss * 1000.0)));
  }
  if (!secure_dir.empty()) {
    const std::string who = identity.empty() ? self : identity;
    if (who.empty()) {
      throw std::invalid_argument("--secure " + secure_dir + ": no identity; pass --identity NAME");
    }
    t.security = transport::SecurityFilesFor(secure_dir, who);
  }
  // The run's key (RunMembership): this node's writers carry it, and in a plain run its loop
  // readers admit only writers that do. Checked here, at the edge, before any DDS entity exists.
  const std::string me = self.empty() ? std::string("tool") : self;
  std::optional<std::string> key;
  try {
    key = transport::RunKeyFromEnvironment();
  } catch (const std::invalid_argument& e) {
    throw model::InputError(fmt::format("dofc {}: {}", me, e.what()));
  }
  if (key) {
    t.run_key = *key;
  } else if (secure_dir.empty() && !NeedsRunKey(self) && self != transport::kLauncherNode) {
    std::fprintf(stderr,
                 "dofc %s: note: %s is not set: a plain run's nodes refuse this process's "
                 "samples as foreign_writer; set it to the run's key (<run dir>/run.key) to "
                 "publish into a run\n",
                 me.c_str(), transport::kRunKeyVariable);
  } else if (secure_dir.empty() && NeedsRunKey(self)) {
    throw model::InputError(fmt::format(
        "dofc {}: {} is not set: in a plain (not --secure) run every node needs the run's key, "
        "else the other nodes refuse its samples as foreign_writer; `dofc testbed run` sets it "
        "for the nodes it starts; to start nodes yourself, export the same key to all of them "
        "(e.g. export {}=$(od -An -N16 -tx1 /dev/urandom | tr -d ' \\n')), or run with --secure",
        me, transport::kRunKeyVariable, transport::kRunKeyVariable));
  }
  return t;
}

void AddJoinOptions(CLI::App* app, JoinOptions& o) {
  app->add_option("--domain", o.domain_id, "DDS domain id of the run (0..232)")->required();
  app->add_option("--partition", o.partition, "DDS partition of the run");
  app->add_flag("--all-interfaces", o.all_interfaces,
                "Use Cyclone's default interfaces (or CYCLONEDDS_URI) instead of loopback");
  app->add_option("--xmit-loss", o.xmit_loss,
                  "Drop this fraction of every outgoing packet inside Cyclone (XmitLossiness)")
      ->check(CLI::Range(0.0, 0.999));
  app->add_option("--faults", o.faults_path,
                  "Fault-injection plan (faults.json written by the launcher)");
  app->add_option("--interface", o.interface_address,
                  "Bind DDS to this IPv4 address only, multicast off (multi-host runs)");
  app->add_option("--peers", o.peers,
                  "Unicast discovery peers (IPv4 addresses of the other hosts), with --interface")
      ->delimiter(',');
  app->add_option("--secure", o.secure_dir,
                  "DDS Security material from 'dofc security init DIR' (authentication, access "
                  "control, encryption)");
  app->add_option("--identity", o.identity,
                  "Identity under --secure DIR (default: the node's name, e.g. plant, sa-2)");
}

std::unique_ptr<transport::FaultInjector> JoinOptions::MakeInjector(const std::string& self) const {
  if (faults_path.empty()) return nullptr;
  return std::make_unique<transport::FaultInjector>(transport::LoadFaultPlan(faults_path), self);
}

std::atomic<bool>& StopRequested() {
  static std::atomic<bool> flag{false};
  return flag;
}

namespace {
void OnSignal(int) { StopRequested().store(true); }
}  // namespace

void InstallSignalHandler(void (*handler)(int), std::initializer_list<int> signals) {
  struct sigaction sa {};
  sa.sa_handler = handler;
  sigemptyset(&sa.sa_mask);
  for (int sig : signals) sigaction(sig, &sa, nullptr);
}

void InstallStopHandlers() {
  InstallSignalHandler(OnSignal, {SIGINT, SIGTERM});
  // A file-size limit (RLIMIT_FSIZE) makes write() fail with EFBIG, handled like a full disk,
  // instead of killing the node.
  signal(SIGXFSZ, SIG_IGN);
}

void SleepUntilMonotonicNs(int64_t t_ns) {
  timespec ts{};
  ts.tv_sec = t_ns / 1000000000;
  ts.tv_nsec = t_ns % 1000000000;
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    if (StopRequested()) return;
  }
}

DataWait::DataWait(dds_entity_t participant) {
  waitset_ = dds_create_waitset(participant);
  if (waitset_ < 0) {
    throw std::runtime_error(
        fmt::format("dds_create_waitset: {}", dds_strretcode(waitset_)));
  }
}

DataWait::~DataWait() { dds_delete(waitset_); }

void DataWait::Attach(dds_entity_t reader) {
  const dds_entity_t cond = dds_create_readcondition(reader, DDS_ANY_STATE);
  if (cond < 0) {
    throw std::runtime_error(fmt::format("dds_create_readcondition: {}", dds_strretcode(cond)));
  }
  const dds_return_t rc = dds_waitset_attach(waitset_, cond, reader);
  if (rc < 0) throw std::runtime_error(fmt::format("dds_waitset_attach: {}", dds_strretcode(rc)));
}

bool DataWait::Wait(std::chrono::nanoseconds timeout) {
  const dds_return_t rc =
      dds_waitset_wait(waitset_, nullptr, 0, static_cast<dds_duration_t>(timeout.count()));
  return rc > 0;
}

StatusPublisher::StatusPublisher(transport::Participant& p, std::string name)
    : writer_(p), name_(std::move(name)) {}

void StatusPublisher::Publish(dofc_wire_NodeState state, int64_t step, uint32_t epoch,
                              const std::string& detail, const dofc_wire_NodeProgress& progress) {
  dofc_wire_NodeStatus s{};
  CopyBounded(s.name, name_);
  s.pid = static_cast<int32_t>(::getpid());
  s.state = state;
  s.step = step;
  s.epoch = epoch;
  s.source_time_ns = NowRealtimeNs();
  CopyBounded(s.detail, detail);
  s.progress = progress;
  if (writer_.Write(s) != DDS_RETCODE_OK) ++failures_;
}

bool AcceptStatus(transport::StatusValidator& check, transport::RunMembership* membership,
                  transport::RefusalLog& log, dds_entity_t reader, const dofc_wire_NodeStatus& s,
                  const dds_sample_info_t& info) {
  if (membership != nullptr) {
    const transport::RefusalReason why = membership->Check(info.publication_handle);
    if (why != transport::RefusalReason::kAccepted) {
      // Not one of the run's writers: neither its data nor its liveliness counts.
      if (info.valid_data) log.Count(transport::kStatusTopic, why, reader, info.publication_handle);
      return false;
    }
  }
  if (!info.valid_data) {
    if (info.instance_state != DDS_IST_ALIVE) check.NotAlive(s, info.publication_handle);
    return true;
  }
  const transport::RefusalReason why = check.Check(s, info.publication_handle);
  if (why == transport::RefusalReason::kAccepted) return true;
  log.Count(transport::kStatusTopic, why, reader, info.publication_handle);
  return false;
}

}  // namespace dofc::nodes
