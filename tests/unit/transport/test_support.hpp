#pragma once

// Helpers for the transport tests: unique domain/partition per test, a forked child process
// that is always reaped (killed at the latest when the test ends), and a pipe for handshakes.
// Every wait takes a deadline.

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <exception>
#include <functional>
#include <stdexcept>
#include <string>
#include <thread>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "transport/transport_options.hpp"

namespace dofc::transport::test_support {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

inline Clock::time_point After(Clock::duration d) { return Clock::now() + d; }

/// A domain id in 1..230 unique to this process and call, and a partition unique to both.
inline TransportOptions UniqueOptions(const std::string& test_name) {
  static std::atomic<int> counter{0};
  const int n = counter++;
  const auto pid = static_cast<long>(getpid());
  TransportOptions options;
  options.domain_id = static_cast<uint32_t>(1 + (pid * 7 + n) % 230);
  options.partition = fmt::format("dofc-test-{}-{}-{}", pid, n, test_name);
  options.loopback = true;
  return options;
}

/// A one-directional byte pipe for handshakes between parent and child.
class Pipe {
 public:
  Pipe() {
    if (pipe2(fds_, O_CLOEXEC) != 0) throw std::runtime_error("pipe2 failed");
  }
  ~Pipe() {
    for (int fd : fds_) {
      if (fd >= 0) close(fd);
    }
  }
  Pipe(const Pipe&) = delete;
  Pipe& operator=(const Pipe&) = delete;

  void Send(char c) const {
    const ssize_t n = write(fds_[1], &c, 1);
    (void)n;
  }

  /// Waits for one byte until `deadline`; true if it arrived and equals `expected`.
  bool Receive(char expected, Clock::time_point deadline) const {
    while (true) {
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
      if (left.count() < 0) return false;
      pollfd p{fds_[0], POLLIN, 0};
      const int r = poll(&p, 1, static_cast<int>(left.count()));
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) return false;
      char c = 0;
      if (read(fds_[0], &c, 1) != 1) return false;
      return c == expected;
    }
  }

 private:
  int fds_[2] = {-1, -1};
};

/// Runs `body` in a forked child process. The child exits with body's return value via _exit
/// (an exception: 98), dies with the parent (PR_SET_PDEATHSIG) and after 60 s at most (alarm).
/// The destructor SIGKILLs and reaps a child that is still running, so no process outlives the
/// test. Create it before any DDS entity in the parent: Cyclone threads do not survive fork.
class ChildProcess {
 public:
  explicit ChildProcess(const std::function<int()>& body) {
    std::fflush(nullptr);
    const pid_t parent = getpid();
    pid_ = fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (getppid() != parent) _exit(97);
      alarm(60);
      int code = 98;
      try {
        code = body();
      } catch (const std::exception& e) {
        std::fprintf(stderr, "child: exception: %s\n", e.what());
      } catch (...) {
        std::fprintf(stderr, "child: unknown exception\n");
      }
      std::fflush(nullptr);
      _exit(code);
    }
  }
  ~ChildProcess() {
    if (!reaped_) Kill();
  }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }

  /// Waits for the child to exit until `deadline`. Returns its exit code, 128 + signal if it
  /// was killed by a signal, or -1 if it is still running at the deadline (it is then killed).
  int Wait(Clock::time_point deadline) {
    while (true) {
      int status = 0;
      const pid_t r = waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        reaped_ = true;
        if (WIFEXITED(status)) return WEXITSTATUS(status);
        if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
        return -2;
      }
      if (r < 0) {
        reaped_ = true;
        return -3;
      }
      if (Clock::now() >= deadline) {
        Kill();
        return -1;
      }
      std::this_thread::sleep_for(2ms);
    }
  }

  /// SIGKILL and reap (blocking: SIGKILL cannot be ignored).
  void Kill() {
    if (reaped_) return;
    kill(pid_, SIGKILL);
    int status = 0;
    while (waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
    }
    reaped_ = true;
  }

 private:
  pid_t pid_ = -1;
  bool reaped_ = false;
};

/// True if this process has no child processes left (none running, none unreaped).
inline bool NoChildrenLeft() {
  int status = 0;
  return waitpid(-1, &status, WNOHANG) < 0 && errno == ECHILD;
}

/// Fixture for tests that fork: after each test no child process may be left.
class ForkingTest : public ::testing::Test {
 protected:
  void TearDown() override { EXPECT_TRUE(NoChildrenLeft()) << "a child process was left behind"; }
};

/// Child-side check: prints and returns `code` if `ok` is false, else 0.
#define DOFC_CHILD_CHECK(ok, code, ...)                                     \
  do {                                                                      \
    if (!(ok)) {                                                            \
      std::fprintf(stderr, "child check %d failed: %s\n", code,            \
                   fmt::format(__VA_ARGS__).c_str());                       \
      return code;                                                          \
    }                                                                       \
  } while (false)

}  // namespace dofc::transport::test_support
