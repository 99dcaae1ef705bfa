#include "model/memory_budget.hpp"

#include <fmt/format.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <limits>

#include "model/input_error.hpp"

namespace dofc::model {
namespace {

constexpr double kDenseDoublesPerEntry = 24.0;  // per N x N entry
constexpr double kSparseBytesPerEntry = 100.0;
constexpr double kSparseBytesPerDof = 600.0;
constexpr double kGiB = 1024.0 * 1024.0 * 1024.0;

double PhysicalMemoryBytes() {
  const long pages = sysconf(_SC_PHYS_PAGES);
  const long page = sysconf(_SC_PAGE_SIZE);
  if (pages <= 0 || page <= 0) return std::numeric_limits<double>::infinity();
  return static_cast<double>(pages) * static_cast<double>(page);
}

double AddressSpaceLimitBytes() {
  rlimit limit{};
  if (getrlimit(RLIMIT_AS, &limit) != 0 || limit.rlim_cur == RLIM_INFINITY) {
    return std::numeric_limits<double>::infinity();
  }
  return static_cast<double>(limit.rlim_cur);
}

}  // namespace

double EstimateModelBytes(int64_t dof, int64_t stored_entries) {
  const auto n = static_cast<double>(std::max<int64_t>(dof, 0));
  const auto entries = static_cast<double>(std::max<int64_t>(stored_entries, 0));
  const double sparse = kSparseBytesPerEntry * entries + kSparseBytesPerDof * n;
  if (dof <= kDenseModelLimit) return std::max(sparse, kDenseDoublesPerEntry * 8.0 * n * n);
  return sparse;
}

double ModelMemoryBudgetBytes() {
  return 0.5 * std::min(PhysicalMemoryBytes(), AddressSpaceLimitBytes());
}

void CheckModelFitsMemory(int64_t dof, int64_t stored_entries, const std::string& where) {
  const double need = EstimateModelBytes(dof, stored_entries);
  const double budget = ModelMemoryBudgetBytes();
  if (need <= budget) return;
  const bool as_limited = AddressSpaceLimitBytes() < PhysicalMemoryBytes();
  throw InputError(fmt::format(
      "{}: N = {:.6g} DOF ({:.6g} stored entries) needs ~{:.3g} GB as a {} model, more than the "
      "{:.3g} GB this process may use (half of the {}, {:.3g} GB); use a smaller model",
      where, static_cast<double>(dof), static_cast<double>(stored_entries), need / kGiB,
      dof <= kDenseModelLimit ? "dense" : "sparse", budget / kGiB,
      as_limited ? "address-space limit (ulimit -v)" : "physical memory", 2.0 * budget / kGiB));
}

}  // namespace dofc::model
