#include "skysweep/core/bundle.h"

#include <algorithm>
#include <set>

#include "skysweep/core/error.h"

namespace skysweep {

BundleIndices SelectBundle(int sequence_size, int reference) {
  SKYSWEEP_REQUIRE(reference >= 0 && reference < sequence_size)
      << "reference index " << reference << " outside the sequence of " << sequence_size;
  SKYSWEEP_REQUIRE(reference >= 2 && reference + 2 < sequence_size)
      << "reference frame " << reference
      << " needs two frames before and two after it (sequence has " << sequence_size << " frames)";
  BundleIndices b;
  b.reference = reference;
  b.matching = {reference - 2, reference - 1, reference + 1, reference + 2};
  return b;
}

BundleIndices SelectBundle(const std::vector<std::string>& sequence, const std::string& reference,
                           const std::vector<std::string>& views) {
  auto index_of = [&](const std::string& name) {
    const auto it = std::find(sequence.begin(), sequence.end(), name);
    SKYSWEEP_REQUIRE(it != sequence.end()) << "image '" << name << "' is not in the sequence";
    return static_cast<int>(it - sequence.begin());
  };
  const int ref = index_of(reference);
  if (views.empty()) return SelectBundle(static_cast<int>(sequence.size()), ref);
  SKYSWEEP_REQUIRE_FIELD(views.size() == Bundle::kNumMatching, "views")
      << "needs 4 names (ref-2, ref-1, ref+1, ref+2), got " << views.size();
  BundleIndices b;
  b.reference = ref;
  std::set<int> seen{ref};
  for (int i = 0; i < Bundle::kNumMatching; ++i) {
    b.matching[i] = index_of(views[i]);
    SKYSWEEP_REQUIRE_FIELD(seen.insert(b.matching[i]).second, "views")
        << "lists '" << views[i] << "' twice or as the reference";
  }
  return b;
}

}  // namespace skysweep
