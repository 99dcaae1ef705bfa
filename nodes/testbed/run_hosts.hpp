#pragma once

#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "testbed/netns_hosts.hpp"
#include "testbed/node_common.hpp"
#include "testbed/process_group.hpp"

namespace dofc::nodes {

/// Where and how the nodes of one testbed run join DDS: all on loopback, or each in its own
/// network namespace (NetnsHosts); with or without DDS Security (`dofc security init`
/// material). Owned by the launcher for the whole run (the namespaces live as long as it).
class RunHosts {
 public:
  /// @param mode "loopback" or "netns".
  /// @param secure_dir security material; "" for none.
  /// @param nodes the run's node names (recorder if any, coordinator, sa-<i>…, plant).
  /// @throws model::InputError if the security material lacks a node (names the file and the
  ///   fix); std::runtime_error if the namespaces cannot be made (not root, `ip` failing).
  RunHosts(const std::string& mode, const std::string& secure_dir, std::vector<std::string> nodes);

  bool netns() const { return hosts_ != nullptr; }
  bool secure() const { return !secure_dir_.empty(); }
  const std::string& mode() const { return mode_; }

  /// `base` (domain, partition, …) plus what node `name` needs: --secure DIR, and in netns
  /// mode --interface ADDRESS --peers ALL.
  std::vector<std::string> JoinFlags(const std::vector<std::string>& base,
                                     const std::string& name) const;
  /// The launcher's own participant (identity "launcher", the bridge's address).
  void ConfigureLauncher(JoinOptions& join) const;
  /// Makes the nodes start in their namespaces.
  void Configure(ProcessGroup& group) const;
  /// run.json's "netns" section ({"bridge", "launcher_address", "nodes": {name: {address,
  /// netns}}}), null on loopback; in netns mode also writes OUT/cyclone/<node>.xml.
  nlohmann::json Describe(const std::string& out_dir) const;
  /// report.json's "hosts": {"mode", "netns", "links": {node: LinkStats}}. Call before the
  /// destructor (it reads the veths' counters).
  nlohmann::json Report(const nlohmann::json& described) const;
  /// The namespaces (null on loopback), for link cuts.
  NetnsHosts* hosts() const { return hosts_.get(); }

 private:
  std::string mode_, secure_dir_;
  std::vector<std::string> nodes_;
  std::unique_ptr<NetnsHosts> hosts_;
};

}  // namespace dofc::nodes
