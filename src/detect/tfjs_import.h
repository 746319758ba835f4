// Pretrained backbone import (private to src/detect; LibTorch): TF.js weights -> MobileNetV3, and
// the skysweep backbone file that `skysweep import tfjs-backbone` writes.
#pragma once

#include <string>

#include "mobilenet_v3.h"
#include "skysweep/detect/tfjs_weights.h"

namespace skysweep::detect {

// Copies the TF-slim weights into `net` (shapes checked, stem x255 for 0..1 input). Returns the
// number of convolutions set.
int ImportTfjsBackboneInto(MobileNetV3Impl& net, const TfjsWeights& weights,
                           float hard_swish_scale);

// Loads a backbone file into `net`; one-line errors for a foreign file, another backbone or a
// hard-swish constant that differs from the model config. Returns the number of tensors.
int LoadBackboneFile(MobileNetV3Impl& net, const std::string& path, float hard_swish_scale);

}  // namespace skysweep::detect
