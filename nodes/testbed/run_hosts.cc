#include "testbed/run_hosts.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "model/input_error.hpp"
#include "transport/node_names.hpp"
#include "transport/security_files.hpp"
#include "transport/transport_options.hpp"

namespace dofc::nodes {

namespace fs = std::filesystem;
using nlohmann::json;

RunHosts::RunHosts(const std::string& mode, const std::string& secure_dir,
                   std::vector<std::string> nodes)
    : mode_(mode),
      secure_dir_(secure_dir.empty() ? "" : fs::absolute(secure_dir).string()),
      nodes_(std::move(nodes)) {
  if (mode_ != "loopback" && mode_ != "netns") {
    throw model::InputError(
        fmt::format("dofc testbed run --hosts {}: expected loopback or netns", mode_));
  }
  if (secure()) {
    // Every node's material must be there before anything starts.
    try {
      for (const auto& name : nodes_) transport::SecurityFilesFor(secure_dir_, name);
      transport::SecurityFilesFor(secure_dir_, transport::kLauncherNode);
    } catch (const std::invalid_argument& e) {
      throw model::InputError(fmt::format("dofc testbed run --secure: {}", e.what()));
    }
  }
  if (mode_ == "netns") hosts_ = std::make_unique<NetnsHosts>(nodes_);
}

std::vector<std::string> RunHosts::JoinFlags(const std::vector<std::string>& base,
                                             const std::string& name) const {
  std::vector<std::string> j = base;
  if (secure()) j.insert(j.end(), {"--secure", secure_dir_});
  if (hosts_) {
    j.insert(j.end(), {"--interface", hosts_->Address(name), "--peers",
                       fmt::format("{}", fmt::join(hosts_->Peers(), ","))});
  }
  return j;
}

void RunHosts::ConfigureLauncher(JoinOptions& join) const {
  join.secure_dir = secure_dir_;
  if (hosts_) {
    join.interface_address = hosts_->BridgeAddress();
    join.peers = hosts_->Peers();
  }
}

void RunHosts::Configure(ProcessGroup& group) const {
  if (!hosts_) return;
  for (const auto& name : nodes_) group.SetNetns(name, hosts_->NetnsPath(name));
}

json RunHosts::Describe(const std::string& out_dir) const {
  if (!hosts_) return nullptr;
  json nodes = json::object();
  // What each node's Cyclone runs with (the same document as deploy/cyclone/host.xml).
  const fs::path dir = fs::path(out_dir) / "cyclone";
  fs::create_directories(dir);
  for (const auto& name : nodes_) {
    nodes[name] = {{"address", hosts_->Address(name)}, {"netns", hosts_->NetnsName(name)}};
    std::ofstream(dir / (name + ".xml"))
        << transport::HostConfigXml(hosts_->Address(name), hosts_->Peers()) << '\n';
  }
  return {{"bridge", hosts_->Bridge()},
          {"launcher_address", hosts_->BridgeAddress()},
          {"nodes", nodes}};
}

json RunHosts::Report(const json& described) const {
  json r = {{"mode", mode_}};
  if (!hosts_) return r;
  r["netns"] = described;
  for (const auto& name : nodes_) r["links"][name] = hosts_->LinkStats(name);
  return r;
}

}  // namespace dofc::nodes
