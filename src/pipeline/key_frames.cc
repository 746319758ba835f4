#include "skysweep/pipeline/key_frames.h"

#include "skysweep/core/error.h"

namespace skysweep {

KeyFrameScheduler::KeyFrameScheduler(int key_every) : key_every_(key_every) {
  SKYSWEEP_REQUIRE_FIELD(key_every >= 1, "key_every") << "= " << key_every << " must be >= 1";
}

std::optional<BundleIndices> KeyFrameScheduler::Push() {
  const int newest = num_frames_++;
  const int ref = newest - 2;
  if (!IsKeyFrame(ref)) return std::nullopt;
  BundleIndices b;
  b.reference = ref;
  b.matching = {ref - 2, ref - 1, ref + 1, ref + 2};
  return b;
}

int KeyFrameScheduler::FirstNeededFrame() const {
  // The next key-frame not yet emitted is the smallest k >= 2, k ≡ 2 (mod N), with k + 2 >= num.
  int k = 2;
  const int newest = num_frames_ - 1;
  if (newest - 2 >= 2) {
    k = 2 + ((newest - 2 - 2) / key_every_ + 1) * key_every_;
  }
  return k - 2;
}

}  // namespace skysweep
