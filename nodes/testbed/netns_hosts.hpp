#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace dofc::nodes {

/// Several "hosts" on one machine for a testbed run (`dofc testbed run --hosts netns`): every
/// node gets its own Linux network namespace with one veth link to a bridge in the launcher's
/// namespace and its own IPv4 address in a /26 of 198.18.0.0/15 (RFC 2544's benchmarking
/// range), unique among the runs on this machine; the bridge itself has the subnet's first
/// address (the launcher's). Needs root (CAP_NET_ADMIN, CAP_SYS_ADMIN) and iproute2's `ip`.
/// RAII: the destructor deletes the namespaces (and with them the veths) and the bridge; the
/// constructor first removes what a killed launcher left behind (names carry the launcher's
/// pid; a pid that no longer runs marks them stale).
class NetnsHosts {
 public:
  /// Creates the bridge and one namespace per name in `nodes` (at most 60).
  /// @throws std::runtime_error naming the `ip` command and its stderr if one fails, or if not
  ///   root ("--hosts netns needs root").
  explicit NetnsHosts(const std::vector<std::string>& nodes);
  ~NetnsHosts();
  NetnsHosts(const NetnsHosts&) = delete;
  NetnsHosts& operator=(const NetnsHosts&) = delete;

  /// The node's address, e.g. "198.18.3.2". @throws std::out_of_range for an unknown node.
  const std::string& Address(const std::string& node) const;
  /// The bridge's (launcher's) address.
  const std::string& BridgeAddress() const { return bridge_address_; }
  /// Every node's address and the bridge's: the unicast discovery peers of everyone.
  std::vector<std::string> Peers() const;
  /// The namespace file of the node (/run/netns/<name>) for ProcessGroup::SetNetns.
  std::string NetnsPath(const std::string& node) const;
  /// The namespace name of the node, e.g. "dofc-1234-sa-2".
  std::string NetnsName(const std::string& node) const;
  /// The bridge's interface name (for a capture: tshark -i <bridge>).
  const std::string& Bridge() const { return bridge_; }
  /// Sets the node's link down (cut) or up (restored): its veth on the bridge side.
  /// Never throws; returns false (and the reason in *error) if `ip` failed.
  bool SetLink(const std::string& node, bool up, std::string* error);
  /// The node's traffic so far, seen from the node (its veth's counters, sides swapped):
  /// {"tx_packets", "rx_packets", "tx_bytes", "rx_bytes", "rx_dropped"}. Never throws
  /// (missing counters read as -1).
  nlohmann::json LinkStats(const std::string& node) const;

 private:
  struct Host {
    std::string node, netns, veth, address;
  };
  const Host& Find(const std::string& node) const;
  void Teardown() noexcept;

  std::string bridge_, bridge_address_;
  std::vector<Host> hosts_;
};

/// Runs `ip ARGS…` and returns its exit status; its stderr in *error, its stdout in *output
/// (each if not null).
int RunIp(const std::vector<std::string>& args, std::string* error, std::string* output = nullptr);

}  // namespace dofc::nodes
