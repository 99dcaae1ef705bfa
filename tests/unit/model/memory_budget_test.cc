#include "model/memory_budget.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <string>

#include "model/input_error.hpp"

namespace dofc::model {
namespace {

using ::testing::HasSubstr;

std::string ErrorOf(int64_t dof, int64_t entries) {
  try {
    CheckModelFitsMemory(dof, entries, "s.pbtxt:3: structure.chain");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(MemoryBudget, EstimatesGrowWithTheModelAndAreDenseBelowTheLimit) {
  EXPECT_LT(EstimateModelBytes(10, 40), EstimateModelBytes(100, 400));
  // Dense at the limit: 24 doubles per N x N entry.
  EXPECT_DOUBLE_EQ(EstimateModelBytes(kDenseModelLimit, 0), 24.0 * 8.0 * 2000.0 * 2000.0);
  // Sparse above: linear in N and the entries.
  EXPECT_DOUBLE_EQ(EstimateModelBytes(1'000'000, 4'000'000), 600e6 + 400e6);
  EXPECT_GT(ModelMemoryBudgetBytes(), 0.0);
}

TEST(MemoryBudget, ThesisSizedAndMillionDofModelsFitAHundredMillionDoNot) {
  EXPECT_EQ(ErrorOf(10, 40), "");
  EXPECT_EQ(ErrorOf(2000, 8000), "");
  const std::string e = ErrorOf(100'000'000, 400'000'000);
  EXPECT_THAT(e, HasSubstr("s.pbtxt:3: structure.chain: N = 1e+08 DOF (4e+08 stored entries) "
                           "needs ~93.1 GB as a sparse model, more than the "));
  EXPECT_THAT(e, HasSubstr("use a smaller model"));
}

TEST(MemoryBudget, TheAddressSpaceLimitLowersTheBudget) {
  // In a child, so the limit does not stay with the test process.
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    rlimit limit{std::uint64_t{1} << 31, std::uint64_t{1} << 31};  // 2 GiB
    if (setrlimit(RLIMIT_AS, &limit) != 0) _exit(10);
    if (ModelMemoryBudgetBytes() != 0.5 * 2147483648.0) _exit(11);
    // 2,000,000 DOF take ~1.9 GB: more than half of 2 GiB.
    const std::string e = ErrorOf(2'000'000, 8'000'000);
    if (e.find("more than the 1 GB this process may use (half of the address-space limit "
               "(ulimit -v), 2 GB)") == std::string::npos) {
      _exit(12);
    }
    _exit(0);
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "10: setrlimit, 11: budget, 12: message";
}

}  // namespace
}  // namespace dofc::model
