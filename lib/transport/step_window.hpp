#pragma once

#include <cstdint>

namespace dofc::transport {

/// The steps a receiver at step k accepts: [k - behind, k + ahead] (both >= 0). A receiver with
/// no step yet (k < 0) accepts any step >= 0. Overflow-safe for every int64 step.
struct StepWindow {
  int64_t behind = 0;
  int64_t ahead = 0;

  bool Contains(int64_t step, int64_t k) const noexcept {
    if (step < 0) return false;
    if (k < 0) return true;
    // k - behind and k + ahead cannot overflow for k >= 0 and bounds below 2^62.
    return step >= k - behind && step <= k + ahead;
  }
};

}  // namespace dofc::transport
