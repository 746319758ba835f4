// A bundle: the reference view and its four matching views, ordered by acquisition time.
//
// matching[0..3] = ref-2, ref-1, ref+1, ref+2. The depth engine's occlusion handling sums the
// costs of the LEFT subset {ref-1, ref-2} and of the RIGHT subset {ref+1, ref+2} separately and
// keeps the per-pixel minimum, so the subsets are explicit here.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "skysweep/core/camera.h"
#include "skysweep/core/image.h"

namespace skysweep {

// One view of a bundle. The image is a view: the caller owns the pixels and keeps them alive
// while the bundle is used (the pipeline's frame window, a loader's buffers), so forming a bundle
// copies no image.
struct BundleView {
  std::string name;                     // image name (as in the sparse model)
  Camera camera;                        // camera of `image` at its stored size
  ImageView<const std::uint8_t> image;  // RGB (3 channels) or gray (1 channel)
};

struct Bundle {
  static constexpr int kNumMatching = 4;
  static constexpr std::array<int, 2> kLeft = {1, 0};   // matching indices of ref-1, ref-2
  static constexpr std::array<int, 2> kRight = {2, 3};  // matching indices of ref+1, ref+2

  BundleView reference;
  std::array<BundleView, kNumMatching> matching;  // ref-2, ref-1, ref+1, ref+2

  const BundleView& Left(int i) const { return matching[kLeft[i]]; }    // i=0: ref-1, 1: ref-2
  const BundleView& Right(int i) const { return matching[kRight[i]]; }  // i=0: ref+1, 1: ref+2
};

// Indices into a sequence (in acquisition order) of one bundle.
struct BundleIndices {
  int reference = -1;
  std::array<int, Bundle::kNumMatching> matching{};  // ref-2, ref-1, ref+1, ref+2
};

// The two frames before and the two after `reference` in a sequence of `sequence_size` frames.
// Throws InputError when the reference lacks two neighbours on either side.
BundleIndices SelectBundle(int sequence_size, int reference);

// Same by name: `sequence` lists image names in acquisition order (callers sort by name unless a
// list was given). With `views` non-empty (four names, ref-2, ref-1, ref+1, ref+2) those are used
// instead, after checking that they exist and differ from the reference.
BundleIndices SelectBundle(const std::vector<std::string>& sequence, const std::string& reference,
                           const std::vector<std::string>& views = {});

}  // namespace skysweep
