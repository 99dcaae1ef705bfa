#include "testbed/process_group.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sched.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <thread>

namespace dofc::nodes {

ProcessGroup::~ProcessGroup() { Stop(std::chrono::milliseconds(0)); }

pid_t ProcessGroup::Spawn(const std::string& name, const std::vector<std::string>& argv,
                          const std::string& log_path) {
  const int log = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (log < 0) {
    throw std::runtime_error(fmt::format("Testbed: cannot open log '{}' for {}: {}", log_path,
                                         name, std::strerror(errno)));
  }
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  int netns = -1;
  if (auto it = netns_.find(name); it != netns_.end()) {
    netns = ::open(it->second.c_str(), O_RDONLY | O_CLOEXEC);
    if (netns < 0) {
      ::close(log);
      throw std::runtime_error(fmt::format("Testbed: cannot open network namespace '{}' for {}: {}",
                                           it->second, name, std::strerror(errno)));
    }
  }
  const pid_t parent = ::getpid();
  const pid_t leader = group_;
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(log);
    if (netns >= 0) ::close(netns);
    throw std::runtime_error(fmt::format("Testbed: fork for {} failed: {}", name,
                                         std::strerror(errno)));
  }
  if (pid == 0) {
    // Child: join the run's group, die with the launcher, log to the file.
    ::setpgid(0, leader > 0 ? leader : 0);
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);
    ::dup2(log, STDOUT_FILENO);
    ::dup2(log, STDERR_FILENO);
    if (netns >= 0 && ::setns(netns, CLONE_NEWNET) != 0) {
      const std::string msg = fmt::format("setns for {} failed: {}\n", name, std::strerror(errno));
      [[maybe_unused]] const ssize_t w = ::write(STDERR_FILENO, msg.data(), msg.size());
      ::_exit(127);
    }
    ::execv(args[0], args.data());
    const std::string msg = fmt::format("exec {} failed: {}\n", args[0], std::strerror(errno));
    [[maybe_unused]] const ssize_t w = ::write(STDERR_FILENO, msg.data(), msg.size());
    ::_exit(127);
  }
  // Parent: set the group too (whichever runs first wins; both are the same).
  ::setpgid(pid, leader > 0 ? leader : pid);
  if (group_ < 0) group_ = pid;
  ::close(log);
  if (netns >= 0) ::close(netns);
  children_.push_back(Child{name, pid, -1});
  return pid;
}

void ProcessGroup::SetNetns(const std::string& name, const std::string& netns_path) {
  if (netns_path.empty()) {
    netns_.erase(name);
  } else {
    netns_[name] = netns_path;
  }
}

bool ProcessGroup::Poll() {
  bool none = true;
  for (auto& c : children_) {
    if (!c.running()) continue;
    int status = 0;
    const pid_t r = ::waitpid(c.pid, &status, WNOHANG);
    if (r == c.pid) {
      c.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    } else {
      none = false;
    }
  }
  return none;
}

bool ProcessGroup::WaitAll(std::chrono::steady_clock::time_point deadline) {
  while (!Poll()) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

void ProcessGroup::Signal(int signal) {
  if (group_ > 0) ::kill(-group_, signal);
}

void ProcessGroup::Stop(std::chrono::milliseconds grace) {
  if (Poll()) return;
  if (grace.count() > 0) {
    Signal(SIGTERM);
    if (WaitAll(std::chrono::steady_clock::now() + grace)) return;
  }
  Signal(SIGKILL);
  for (auto& c : children_) {
    if (c.running()) ::kill(c.pid, SIGKILL);  // a child that left the group
  }
  WaitAll(std::chrono::steady_clock::now() + std::chrono::seconds(5));
}

void ProcessGroup::Stop(const std::string& name, std::chrono::milliseconds grace) {
  // Reaps until the newest child `name` exited or `deadline`; true if it did.
  auto wait = [this, &name](std::chrono::steady_clock::time_point deadline) {
    for (;;) {
      Poll();
      if (!Find(name)->running()) return true;
      if (std::chrono::steady_clock::now() >= deadline) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  };
  if (!Kill(name, SIGTERM) || wait(std::chrono::steady_clock::now() + grace)) return;
  Kill(name, SIGKILL);
  wait(std::chrono::steady_clock::now() + std::chrono::seconds(5));
}

ProcessGroup::Child* ProcessGroup::Find(const std::string& name) {
  for (auto it = children_.rbegin(); it != children_.rend(); ++it) {
    if (it->name == name) return &*it;
  }
  return nullptr;
}

bool ProcessGroup::Kill(const std::string& name, int signal) {
  Child* c = Find(name);
  if (c == nullptr || !c->running()) return false;
  return ::kill(c->pid, signal) == 0;
}

}  // namespace dofc::nodes
