#include "model/huge_page_heap.hpp"

#include <malloc.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <cstring>

namespace dofc::model {
namespace {

constexpr int kHeapStepBytes = 1 << 30;  // M_TOP_PAD and M_TRIM_THRESHOLD
constexpr uintptr_t kPageBytes = 4096;

bool Limited(int resource) {
  rlimit limit{};
  return getrlimit(resource, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY;
}

}  // namespace

HugePageHeap UseHugePageHeap() {
  HugePageHeap out;
  const char* env = std::getenv("DOFC_HUGE_PAGES");
  if (env != nullptr && std::strcmp(env, "0") == 0) {
    out.why = "DOFC_HUGE_PAGES=0";
    return out;
  }
  if (Limited(RLIMIT_AS) || Limited(RLIMIT_DATA)) {
    out.why = "an address-space or data-size limit is set (ulimit -v / -d)";
    return out;
  }
  if (mallopt(M_MMAP_MAX, 0) != 1 || mallopt(M_TRIM_THRESHOLD, kHeapStepBytes) != 1 ||
      mallopt(M_TOP_PAD, kHeapStepBytes) != 1) {
    out.why = "glibc refused mallopt";
    return out;
  }
  // One allocation makes the heap grow by the new step; the advice covers what it spans now.
  void* probe = std::malloc(size_t{4} << 20);
  if (probe == nullptr) {
    out.why = "the heap could not grow";
    return out;
  }
  const uintptr_t start = (reinterpret_cast<uintptr_t>(probe) + kPageBytes - 1) & ~(kPageBytes - 1);
  const auto top = reinterpret_cast<uintptr_t>(sbrk(0));
  const int advised =
      top > start ? madvise(reinterpret_cast<void*>(start), top - start, MADV_HUGEPAGE) : -1;
  const int error = errno;
  std::free(probe);
  if (advised != 0) {
    out.why = top > start ? std::string("madvise(MADV_HUGEPAGE): ") + std::strerror(error)
                          : std::string("the heap is not where sbrk says");
    return out;
  }
  out.applied = true;
  return out;
}

}  // namespace dofc::model
