// Online key-frame scheduling for five-image bundles.
//
// Frames arrive one by one in acquisition order (index 0, 1, 2, ...). Frame k is a key-frame when
// it has two frames before it and (k - 2) % key_every == 0; its bundle (k-2, k-1, k, k+1, k+2) is
// complete as soon as frame k+2 arrives, so the scheduler emits it then and from that moment needs
// no frame older than k+3-2 = the next key-frame's ref-2. It therefore never holds more than the
// five frames of the bundle being completed (for key_every <= 5; fewer than that for larger steps).
#pragma once

#include <optional>

#include "skysweep/core/bundle.h"

namespace skysweep {

class KeyFrameScheduler {
 public:
  // key_every >= 1 (1 = every frame that has two neighbours on each side).
  explicit KeyFrameScheduler(int key_every);

  // Registers the next frame (its index is the number of frames pushed before). Returns the bundle
  // whose second successor it is when that bundle's reference is a key-frame.
  std::optional<BundleIndices> Push();

  // Frames with index < this value will never be needed again and may be released.
  int FirstNeededFrame() const;
  int num_frames() const { return num_frames_; }
  bool IsKeyFrame(int index) const { return index >= 2 && (index - 2) % key_every_ == 0; }

 private:
  int key_every_;
  int num_frames_ = 0;
};

}  // namespace skysweep
