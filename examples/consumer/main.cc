// Renders a small synthetic flight, estimates the depth of its middle frame with the installed
// skysweep library and compares it with the rendered depth. Exit 0 when at least 80 % of the
// valid pixels are within 5 % of the truth.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "skysweep/core/bundle.h"
#include "skysweep/depth/depth_engine.h"
#include "skysweep/synth/synth.h"

int main() {
  skysweep::synth::FlightOptions flight;
  flight.frames = 5;
  flight.width = 320;
  flight.height = 180;
  const auto frames = skysweep::synth::RenderFlight(flight, /*seed=*/3);

  skysweep::Bundle bundle;
  auto view = [&](int i) {
    return skysweep::BundleView{frames[i].name, frames[i].camera, frames[i].image.view()};
  };
  bundle.reference = view(2);
  bundle.matching = {view(0), view(1), view(3), view(4)};

  float lo = 1e30f, hi = 0;
  const skysweep::ImageF32& truth = frames[2].depth;
  for (int y = 0; y < truth.height(); ++y) {
    for (int x = 0; x < truth.width(); ++x) {
      if (truth(x, y) > 0) lo = std::min(lo, truth(x, y)), hi = std::max(hi, truth(x, y));
    }
  }
  skysweep::depth::DepthOptions options;
  options.scale = 1.0;
  options.min_depth = 0.9 * lo;
  options.max_depth = 1.1 * hi;
  options.plane_sets[0].num_planes = 128;
  const auto result = skysweep::depth::EstimateDepth(bundle, {}, options);

  long long valid = 0, good = 0;
  for (int y = 0; y < result.depth.height(); ++y) {
    for (int x = 0; x < result.depth.width(); ++x) {
      const float z = result.depth(x, y), t = truth(x, y);
      if (z <= 0 || t <= 0) continue;
      ++valid;
      good += std::abs(z - t) <= 0.05f * t;
    }
  }
  const double share = valid ? double(good) / valid : 0.0;
  std::printf("skysweep %s kernels: %lld valid pixels, %.3f within 5 %% of the rendered depth\n",
              skysweep::depth::ActiveSimdLevel(), valid, share);
  return share >= 0.8 ? 0 : 1;
}
