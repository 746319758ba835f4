// The allocator policy of allocator.h: mallopt() on glibc, nothing elsewhere.
#include "skysweep/core/allocator.h"

#include <cstdlib>
#include <cstring>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace skysweep {
namespace {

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
                  mallopt(M_TOP_PAD, 256 * kMiB) == 1;
  p.tuned = ok;
  if (!ok) p.reason = "mallopt refused";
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
