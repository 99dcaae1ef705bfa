// UseHugePageHeap changes the whole process's allocator: every case runs in a forked child.
#include "model/huge_page_heap.hpp"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

namespace dofc::model {
namespace {

// Runs `body` in a child; its exit status is the test's verdict (0 = pass).
int InChild(const std::function<int()>& body) {
  const pid_t pid = fork();
  if (pid < 0) return -1;
  if (pid == 0) _exit(body());
  int status = 0;
  if (waitpid(pid, &status, 0) != pid || !WIFEXITED(status)) return -2;
  return WEXITSTATUS(status);
}

// Kibibytes of anonymous memory on transparent huge pages in this process.
long AnonHugePagesKiB() {
  std::ifstream smaps("/proc/self/smaps_rollup");
  std::string key;
  long value = 0;
  while (smaps >> key) {
    if (key == "AnonHugePages:" && smaps >> value) return value;
    smaps.ignore(1 << 12, '\n');
  }
  return -1;
}

// The kernel's transparent-huge-page mode: "always", "madvise" or "never" ("" if unknown).
std::string ThpMode() {
  std::ifstream f("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string line;
  std::getline(f, line);
  for (const char* mode : {"always", "madvise", "never"}) {
    if (line.find(std::string("[") + mode + "]") != std::string::npos) return mode;
  }
  return "";
}

bool ThpAllowsMadvise() { return ThpMode() == "madvise" || ThpMode() == "always"; }

TEST(HugePageHeap, LargeMatricesLandOnHugePages) {
  if (!ThpAllowsMadvise()) GTEST_SKIP() << "transparent huge pages are off on this kernel";
  EXPECT_EQ(InChild([] {
              unsetenv("DOFC_HUGE_PAGES");
              const HugePageHeap h = UseHugePageHeap();
              if (!h.applied) return 10;
              if (!h.why.empty()) return 11;
              const long before = AnonHugePagesKiB();
              // 64 MiB, as a dense 2000 x 2000 design's matrices are, touched once.
              std::vector<double> big(size_t{8} << 20, 1.0);
              const long after = AnonHugePagesKiB();
              return big[12345] == 1.0 && after - before >= 32 * 1024 ? 0 : 12;
            }),
            0)
      << "10: not applied, 11: a reason although applied, 12: under 32 MiB on huge pages";
}

TEST(HugePageHeap, TheEnvironmentSwitchesItOff) {
  EXPECT_EQ(InChild([] {
              setenv("DOFC_HUGE_PAGES", "0", 1);
              const HugePageHeap h = UseHugePageHeap();
              return !h.applied && h.why == "DOFC_HUGE_PAGES=0" ? 0 : 10;
            }),
            0);
}

TEST(HugePageHeap, AnAddressSpaceLimitKeepsTheDefaultAllocator) {
  EXPECT_EQ(InChild([] {
              unsetenv("DOFC_HUGE_PAGES");
              rlimit limit{std::uint64_t{1} << 33, std::uint64_t{1} << 33};  // 8 GiB
              if (setrlimit(RLIMIT_AS, &limit) != 0) return 9;
              const HugePageHeap h = UseHugePageHeap();
              if (h.applied) return 10;
              if (h.why != "an address-space or data-size limit is set (ulimit -v / -d)") return 11;
              // The allocator is the default one: a large block is its own mapping on 4 KiB
              // pages (with THP in madvise mode), as before.
              const long before = AnonHugePagesKiB();
              std::vector<double> big(size_t{8} << 20, 1.0);
              const long after = AnonHugePagesKiB();
              if (big[1] != 1.0) return 12;
              return ThpMode() == "madvise" && after - before >= 32 * 1024 ? 13 : 0;
            }),
            0)
      << "9: setrlimit, 10: applied under a limit, 11: message, 13: huge pages anyway";
}

}  // namespace
}  // namespace dofc::model
