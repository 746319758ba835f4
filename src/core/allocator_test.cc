// The allocator policy (allocator.h): applied once, and the heap advised as huge pages where the
// kernel offers them on request.
#include "skysweep/core/allocator.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

namespace skysweep {
namespace {

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The VmFlags line of the first [heap] mapping in /proc/self/smaps ("" when there is none).
std::string HeapVmFlags() {
  std::istringstream smaps(ReadFile("/proc/self/smaps"));
  std::string line;
  bool in_heap = false;
  while (std::getline(smaps, line)) {
    if (line.find("[heap]") != std::string::npos) in_heap = true;
    if (in_heap && line.rfind("VmFlags:", 0) == 0) return line;
  }
  return "";
}

// Sanitizers bring their own allocator: the brk heap is not where the blocks come from.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kSanitizerAllocator = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
constexpr bool kSanitizerAllocator = true;
#else
constexpr bool kSanitizerAllocator = false;
#endif
#else
constexpr bool kSanitizerAllocator = false;
#endif

TEST(AllocatorTest, AppliedOnceAndTheHeapOnHugePagesWhereOffered) {
  const AllocatorPolicy first = TuneAllocator();
  const AllocatorPolicy again = TuneAllocator();
  EXPECT_EQ(first.tuned, again.tuned);
  EXPECT_EQ(first.heap_huge_page_bytes, again.heap_huge_page_bytes);
  if (!first.tuned) GTEST_SKIP() << "policy not applied: " << first.reason;
  if (kSanitizerAllocator) GTEST_SKIP() << "sanitizer allocator";
  EXPECT_TRUE(first.reason.empty());
  const std::string thp = ReadFile("/sys/kernel/mm/transparent_hugepage/enabled");
  if (thp.find("[madvise]") == std::string::npos && thp.find("[always]") == std::string::npos)
    GTEST_SKIP() << "transparent huge pages not offered: " << thp;
  // The heap's top pad (256 MiB) is in the advised mapping, marked "hg" by the kernel.
  EXPECT_GE(first.heap_huge_page_bytes, std::size_t{256} << 20);
  EXPECT_NE(HeapVmFlags().find(" hg"), std::string::npos) << HeapVmFlags();
}

}  // namespace
}  // namespace skysweep
