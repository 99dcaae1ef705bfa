#include "testbed/netns_hosts.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace dofc::nodes {
namespace {

namespace fs = std::filesystem;

constexpr int kMaxHosts = 60;  // a /26 holds 62 hosts: the bridge and 61 nodes

// 198.18.0.0/15 in /26 blocks: 2048 subnets.
constexpr uint32_t kBase = (198u << 24) | (18u << 16);
constexpr uint32_t kSubnets = 2048;

std::string Dotted(uint32_t a) {
  return fmt::format("{}.{}.{}.{}", a >> 24, (a >> 16) & 255, (a >> 8) & 255, a & 255);
}

// IPv4 addresses configured on this namespace's interfaces (to avoid another run's subnet).
std::string AddressList() {
  std::string out;
  RunIp({"-o", "-4", "addr", "show"}, nullptr, &out);
  return out;
}

bool PidRuns(pid_t pid) { return ::kill(pid, 0) == 0 || errno == EPERM; }

// Removes namespaces and bridges "dofc-<pid>-…" / "dbr<pid>" of launchers that no longer run.
void RemoveStale() {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/run/netns", ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("dofc-", 0) != 0) continue;
    const pid_t pid = static_cast<pid_t>(std::atol(name.c_str() + 5));
    if (pid > 0 && !PidRuns(pid)) RunIp({"netns", "delete", name}, nullptr);
  }
  for (const auto& e : fs::directory_iterator("/sys/class/net", ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("dbr", 0) != 0) continue;
    const pid_t pid = static_cast<pid_t>(std::atol(name.c_str() + 3));
    if (pid > 0 && !PidRuns(pid)) RunIp({"link", "delete", name}, nullptr);
  }
}

void Must(const std::vector<std::string>& args) {
  std::string err;
  if (RunIp(args, &err) != 0) {
    throw std::runtime_error(
        fmt::format("Testbed --hosts netns: 'ip {}' failed: {}", fmt::join(args, " "), err));
  }
}

}  // namespace

int RunIp(const std::vector<std::string>& args, std::string* error, std::string* output) {
  std::vector<std::string> argv = {"ip"};
  argv.insert(argv.end(), args.begin(), args.end());
  std::vector<char*> c;
  for (auto& a : argv) c.push_back(a.data());
  c.push_back(nullptr);
  // stderr always, stdout when asked for (both small: `ip` messages and address lists).
  int pipefd[2], outfd[2] = {-1, -1};
  if (::pipe2(pipefd, O_CLOEXEC) != 0 || (output != nullptr && ::pipe2(outfd, O_CLOEXEC) != 0)) {
    if (error != nullptr) *error = "pipe failed";
    return -1;
  }
  const pid_t pid = ::fork();
  if (pid < 0) {
    for (int fd : {pipefd[0], pipefd[1], outfd[0], outfd[1]}) {
      if (fd >= 0) ::close(fd);
    }
    if (error != nullptr) *error = "fork failed";
    return -1;
  }
  if (pid == 0) {
    ::dup2(pipefd[1], STDERR_FILENO);
    const int out = output != nullptr ? outfd[1] : ::open("/dev/null", O_WRONLY);
    if (out >= 0) ::dup2(out, STDOUT_FILENO);
    ::execvp("ip", c.data());
    const char msg[] = "ip (iproute2) not found; install Debian's iproute2 package";
    [[maybe_unused]] const ssize_t w = ::write(STDERR_FILENO, msg, sizeof msg - 1);
    ::_exit(127);
  }
  ::close(pipefd[1]);
  char buf[512];
  if (output != nullptr) {
    ::close(outfd[1]);
    output->clear();
    for (ssize_t r; (r = ::read(outfd[0], buf, sizeof buf)) > 0;) output->append(buf, r);
    ::close(outfd[0]);
  }
  std::string err;
  for (ssize_t r; (r = ::read(pipefd[0], buf, sizeof buf)) > 0;) err.append(buf, r);
  ::close(pipefd[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  while (!err.empty() && err.back() == '\n') err.pop_back();
  if (error != nullptr) *error = err;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

NetnsHosts::NetnsHosts(const std::vector<std::string>& nodes) {
  if (::geteuid() != 0) {
    throw std::runtime_error(
        "Testbed --hosts netns: needs root (network namespaces and veth links need "
        "CAP_NET_ADMIN); run as root or use the default loopback hosts");
  }
  if (nodes.empty() || nodes.size() > kMaxHosts) {
    throw std::runtime_error(
        fmt::format("Testbed --hosts netns: {} nodes, expected 1..{}", nodes.size(), kMaxHosts));
  }
  RemoveStale();
  const pid_t me = ::getpid();
  // A /26 no interface of this machine is in (another run's bridge, a real network).
  const std::string used = AddressList();
  uint32_t subnet = 0;
  for (uint32_t i = 0; i < kSubnets; ++i) {
    const uint32_t s = kBase + ((static_cast<uint32_t>(me) + i) % kSubnets) * 64;
    bool clash = false;
    for (uint32_t h = s; h < s + 64 && !clash; ++h) {
      clash = used.find(" " + Dotted(h) + "/") != std::string::npos;
    }
    if (!clash) {
      subnet = s;
      break;
    }
  }
  if (subnet == 0) throw std::runtime_error("Testbed --hosts netns: no free /26 in 198.18.0.0/15");
  bridge_ = fmt::format("dbr{}", me);
  bridge_address_ = Dotted(subnet + 1);
  try {
    Must({"link", "add", bridge_, "type", "bridge"});
    Must({"addr", "add", bridge_address_ + "/26", "dev", bridge_});
    Must({"link", "set", bridge_, "up"});
    for (size_t i = 0; i < nodes.size(); ++i) {
      Host h{nodes[i], fmt::format("dofc-{}-{}", me, nodes[i]), fmt::format("dv{}x{}", me, i),
             Dotted(subnet + 2 + static_cast<uint32_t>(i))};
      const std::string peer = fmt::format("dp{}x{}", me, i);
      Must({"netns", "add", h.netns});
      hosts_.push_back(h);
      Must({"link", "add", h.veth, "type", "veth", "peer", "name", peer});
      Must({"link", "set", peer, "netns", h.netns});
      Must({"link", "set", h.veth, "master", bridge_});
      Must({"link", "set", h.veth, "up"});
      Must({"-n", h.netns, "link", "set", "lo", "up"});
      Must({"-n", h.netns, "link", "set", peer, "name", "eth0"});
      Must({"-n", h.netns, "addr", "add", h.address + "/26", "dev", "eth0"});
      Must({"-n", h.netns, "link", "set", "eth0", "up"});
    }
  } catch (...) {
    Teardown();
    throw;
  }
}

NetnsHosts::~NetnsHosts() { Teardown(); }

void NetnsHosts::Teardown() noexcept {
  for (const Host& h : hosts_) RunIp({"netns", "delete", h.netns}, nullptr);
  hosts_.clear();
  if (!bridge_.empty()) RunIp({"link", "delete", bridge_}, nullptr);
  bridge_.clear();
}

const NetnsHosts::Host& NetnsHosts::Find(const std::string& node) const {
  for (const Host& h : hosts_) {
    if (h.node == node) return h;
  }
  throw std::out_of_range("NetnsHosts: no host for node '" + node + "'");
}

const std::string& NetnsHosts::Address(const std::string& node) const { return Find(node).address; }

std::vector<std::string> NetnsHosts::Peers() const {
  std::vector<std::string> p = {bridge_address_};
  for (const Host& h : hosts_) p.push_back(h.address);
  return p;
}

std::string NetnsHosts::NetnsPath(const std::string& node) const {
  return "/run/netns/" + Find(node).netns;
}

std::string NetnsHosts::NetnsName(const std::string& node) const { return Find(node).netns; }

bool NetnsHosts::SetLink(const std::string& node, bool up, std::string* error) {
  for (const Host& h : hosts_) {
    if (h.node == node) return RunIp({"link", "set", h.veth, up ? "up" : "down"}, error) == 0;
  }
  if (error != nullptr) *error = "no host for node " + node;
  return false;
}

nlohmann::json NetnsHosts::LinkStats(const std::string& node) const {
  auto counter = [](const std::string& veth, const char* name) -> int64_t {
    std::ifstream f("/sys/class/net/" + veth + "/statistics/" + name);
    int64_t v = -1;
    f >> v;
    return f ? v : -1;
  };
  for (const Host& h : hosts_) {
    if (h.node != node) continue;
    // The bridge side's tx is what the node received, and the other way round.
    return {{"tx_packets", counter(h.veth, "rx_packets")},
            {"rx_packets", counter(h.veth, "tx_packets")},
            {"tx_bytes", counter(h.veth, "rx_bytes")},
            {"rx_bytes", counter(h.veth, "tx_bytes")},
            {"rx_dropped", counter(h.veth, "tx_dropped")}};
  }
  return nlohmann::json::object();
}

}  // namespace dofc::nodes
