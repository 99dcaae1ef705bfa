#pragma once
// Runs the `dofc` binary (DOFC_BINARY) as a user would, for the CLI and integration tests: fork +
// execv (no shell), a deadline on every wait, and the child's whole process group killed on
// timeout or when a Background goes out of scope, so no test leaves a process behind.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ostream>
#include <random>
#include <string>
#include <thread>
#include <vector>

namespace dofc::testing {

// Process runner: fork + execv (no shell), stdout and stderr through pipes read with poll()
// under a deadline; on timeout the child's process group is killed.

struct RunResult {
  int exit_code = -1;  ///< Exit status, or 128 + signal number.
  bool timed_out = false;
  std::string out;
  std::string err;
};

inline std::ostream& operator<<(std::ostream& os, const RunResult& r) {
  return os << "exit " << r.exit_code << (r.timed_out ? " (timed out)" : "") << "\n--- stdout:\n"
            << r.out << "\n--- stderr:\n"
            << r.err;
}

/// Runs `binary` (a path) with `args` as RunDofc does; `address_space_bytes` > 0 limits the
/// child's address space (RLIMIT_AS), so that an allocation beyond it fails in the child.
inline RunResult RunBinary(const std::string& binary, const std::vector<std::string>& args,
                           std::chrono::milliseconds deadline = std::chrono::seconds(60),
                           rlim_t address_space_bytes = 0) {
  std::vector<std::string> strings{binary};
  strings.insert(strings.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& s : strings) argv.push_back(s.data());
  argv.push_back(nullptr);

  RunResult result;
  int out_pipe[2];
  int err_pipe[2];
  if (pipe2(out_pipe, O_CLOEXEC) != 0 || pipe2(err_pipe, O_CLOEXEC) != 0) {
    ADD_FAILURE() << "pipe2: " << std::strerror(errno);
    return result;
  }
  const pid_t pid = fork();
  if (pid < 0) {
    ADD_FAILURE() << "fork: " << std::strerror(errno);
    return result;
  }
  if (pid == 0) {
    // Child: only async-signal-safe calls until execv.
    setpgid(0, 0);
    if (address_space_bytes > 0) {
      const rlimit limit{address_space_bytes, address_space_bytes};
      setrlimit(RLIMIT_AS, &limit);
    }
    dup2(out_pipe[1], STDOUT_FILENO);
    dup2(err_pipe[1], STDERR_FILENO);
    const int null = open("/dev/null", O_RDONLY);
    if (null >= 0) dup2(null, STDIN_FILENO);
    execv(argv[0], argv.data());
    _exit(127);
  }
  setpgid(pid, pid);  // Also in the parent, so the group exists before any kill.
  close(out_pipe[1]);
  close(err_pipe[1]);

  pollfd fds[2] = {{out_pipe[0], POLLIN, 0}, {err_pipe[0], POLLIN, 0}};
  std::string* sinks[2] = {&result.out, &result.err};
  const auto end = std::chrono::steady_clock::now() + deadline;
  char buffer[1 << 16];
  while (fds[0].fd >= 0 || fds[1].fd >= 0) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        end - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      result.timed_out = true;
      kill(-pid, SIGKILL);
      break;
    }
    const int ready = poll(fds, 2, static_cast<int>(left.count()));
    if (ready < 0 && errno != EINTR) {
      ADD_FAILURE() << "poll: " << std::strerror(errno);
      kill(-pid, SIGKILL);
      break;
    }
    for (int i = 0; i < 2 && ready > 0; ++i) {
      if (fds[i].fd < 0 || fds[i].revents == 0) continue;
      const ssize_t got = read(fds[i].fd, buffer, sizeof(buffer));
      if (got > 0) {
        sinks[i]->append(buffer, static_cast<size_t>(got));
      } else if (got == 0 || (errno != EINTR && errno != EAGAIN)) {
        close(fds[i].fd);
        fds[i].fd = -1;
      }
    }
  }
  for (const pollfd& p : fds) {
    if (p.fd >= 0) close(p.fd);
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return result;
}

inline RunResult RunDofc(const std::vector<std::string>& args,
                         std::chrono::milliseconds deadline = std::chrono::seconds(60)) {
  return RunBinary(DOFC_BINARY, args, deadline);
}

/// A `dofc` process (or `binary`, looked up in PATH) running in the background in its own
/// process group, output to a file.
class Background {
 public:
  Background(const std::vector<std::string>& args, const std::string& log_path)
      : Background(DOFC_BINARY, args, log_path) {}
  Background(const std::string& binary, const std::vector<std::string>& args,
             const std::string& log_path) {
    std::vector<std::string> strings{binary};
    strings.insert(strings.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (std::string& s : strings) argv.push_back(s.data());
    argv.push_back(nullptr);
    const int log = open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    pid_ = fork();
    if (pid_ == 0) {
      setpgid(0, 0);
      if (log >= 0) {
        dup2(log, STDOUT_FILENO);
        dup2(log, STDERR_FILENO);
      }
      execvp(argv[0], argv.data());
      _exit(127);
    }
    if (pid_ > 0) setpgid(pid_, pid_);
    if (log >= 0) close(log);
  }
  ~Background() {
    if (pid_ > 0 && exit_code_ < 0) {
      kill(-pid_, SIGKILL);
      int status = 0;
      waitpid(pid_, &status, 0);
    }
  }
  Background(const Background&) = delete;
  Background& operator=(const Background&) = delete;

  pid_t pid() const { return pid_; }
  void Signal(int sig) const { kill(pid_, sig); }
  /// Exit status (128 + signal when killed), or -1 if still running at the deadline.
  int Wait(std::chrono::milliseconds deadline) {
    const auto end = std::chrono::steady_clock::now() + deadline;
    while (exit_code_ < 0) {
      int status = 0;
      const pid_t r = waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        break;
      }
      if (std::chrono::steady_clock::now() > end) return -1;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return exit_code_;
  }

 private:
  pid_t pid_ = -1;
  int exit_code_ = -1;
};

/// True while a process with this pid exists and is not a zombie.
inline bool Alive(pid_t pid) {
  if (pid <= 0 || kill(pid, 0) != 0) return false;
  FILE* f = fopen(("/proc/" + std::to_string(pid) + "/stat").c_str(), "r");
  if (f == nullptr) return false;
  char state = '?';
  const int got = fscanf(f, "%*d %*s %c", &state);
  fclose(f);
  return got == 1 && state != 'Z';
}

/// For a test that starts a plain run's nodes itself (not through `dofc testbed run`): sets
/// DOFC_RUN_KEY, which every child inherits, to a fresh key of this test while in scope, so that
/// the nodes (and a `dofc bag play` meant to feed them) recognise each other as one run.
class ScopedRunKey {
 public:
  ScopedRunKey() {
    if (const char* v = getenv(kVariable)) saved_ = v;
    std::random_device rd;
    char key[33];
    std::snprintf(key, sizeof key, "%08x%08x%08x%08x", rd(), rd(), rd(), rd());
    key_ = key;
    setenv(kVariable, key_.c_str(), 1);
  }
  ~ScopedRunKey() {
    if (saved_.empty()) {
      unsetenv(kVariable);
    } else {
      setenv(kVariable, saved_.c_str(), 1);
    }
  }
  ScopedRunKey(const ScopedRunKey&) = delete;
  ScopedRunKey& operator=(const ScopedRunKey&) = delete;
  const std::string& key() const { return key_; }

  static constexpr const char* kVariable = "DOFC_RUN_KEY";

 private:
  std::string key_;
  std::string saved_;
};

}  // namespace dofc::testing
