// The allocator policy of allocator.h: mallopt() on glibc, nothing elsewhere.
#include "skysweep/core/allocator.h"

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#if defined(__GLIBC__)
#include <malloc.h>
#endif
#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace skysweep {
namespace {

#if defined(__GLIBC__) && defined(__linux__) && defined(MADV_HUGEPAGE)
// Grows the main heap by its top pad (one malloc + free below the mmap threshold; the trim
// threshold keeps the pad) and advises the whole [heap] mapping as transparent huge pages, as
// glibc's start-up tunable glibc.malloc.hugetlb=1 does. Returns the advised bytes (0 = none).
std::size_t AdviseHeapHugePages() {
  void* volatile block = std::malloc(std::size_t{16} << 20);  // volatile: not elided
  std::free(block);
  std::FILE* maps = std::fopen("/proc/self/maps", "r");
  if (maps == nullptr) return 0;
  std::uintptr_t lo = 0, hi = 0;
  char line[512];
  while (std::fgets(line, sizeof line, maps) != nullptr) {
    if (std::strstr(line, "[heap]") == nullptr) continue;
    unsigned long a = 0, b = 0;
    if (std::sscanf(line, "%lx-%lx", &a, &b) == 2) lo = a, hi = b;
    break;
  }
  std::fclose(maps);
  if (hi <= lo || madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE) != 0) return 0;
  return hi - lo;
}
#else
std::size_t AdviseHeapHugePages() { return 0; }
#endif

AllocatorPolicy Apply() {
  AllocatorPolicy p;
  const char* choice = std::getenv("SKYSWEEP_MALLOC");
  if (choice != nullptr && std::strcmp(choice, "system") == 0) {
    p.reason = "SKYSWEEP_MALLOC=system";
    return p;
  }
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  if (tunables != nullptr && std::strstr(tunables, "glibc.malloc.") != nullptr) {
    p.reason = "GLIBC_TUNABLES sets glibc.malloc";
    return p;
  }
#if defined(__GLIBC__)
  constexpr int kMiB = 1 << 20;
  const bool ok = mallopt(M_MMAP_THRESHOLD, 32 * kMiB) == 1 &&
                  mallopt(M_TRIM_THRESHOLD, 1024 * kMiB) == 1 &&
                  mallopt(M_TOP_PAD, 256 * kMiB) == 1 &&
                  (std::getenv("MALLOC_ARENA_MAX") != nullptr || mallopt(M_ARENA_MAX, 1) == 1);
  p.tuned = ok;
  if (!ok) p.reason = "mallopt refused";
  if (ok) p.heap_huge_page_bytes = AdviseHeapHugePages();
#else
  p.reason = "not glibc";
#endif
  return p;
}

}  // namespace

AllocatorPolicy TuneAllocator() {
  static const AllocatorPolicy policy = Apply();
  return policy;
}

}  // namespace skysweep
