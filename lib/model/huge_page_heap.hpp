#pragma once

#include <string>

namespace dofc::model {

/// What UseHugePageHeap did.
struct HugePageHeap {
  bool applied = false;  ///< The heap is on transparent huge pages.
  std::string why;       ///< When not applied: the reason (e.g. "RLIMIT_AS is set").
};

/// Puts this process's heap on transparent huge pages, as numpy does for its large arrays: a
/// dense design at N = 1000 allocates and frees ~50 MB of matrices, and on 4 KiB pages the page
/// faults alone took a quarter of its time on this project's VM (20,000 faults; 1,900 after).
/// glibc then serves every allocation from the main heap (no per-allocation mmap, so freed
/// matrices are reused instead of being unmapped and faulted in again), keeps up to 1 GiB of
/// freed memory instead of returning it, and grows the heap in steps of 1 GiB of address space
/// (not of memory: untouched pages cost nothing), which is advised MADV_HUGEPAGE.
///
/// Call once, at the start of a compute command, before large allocations. Not applied (the
/// default allocator stays) when DOFC_HUGE_PAGES=0, when an address-space or data-size limit
/// is set (ulimit -v / -d: the reserved address space would count against it), or when glibc
/// or the kernel refuse a step. Never throws.
HugePageHeap UseHugePageHeap();

}  // namespace dofc::model
