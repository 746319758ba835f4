// RoI feature pooling written with LibTorch primitives (private to src/detect).
//
// RoiMaxPool: the Fast R-CNN RoI max pooling layer (Girshick 2015): the box, in input pixels, is
// mapped to feature cells [floor(x0 / S), ceil(x1 / S)) and split into P x P bins with bin k of a
// side of length L spanning [floor(k L / P), ceil((k + 1) L / P)) (Caffe's rule), each max-pooled.
// RoiAlign: He et al. 2017 (Mask R-CNN) with "aligned" half-pixel mapping: s x s bilinear samples
// per bin (border clamping) averaged; a direct channels-last loop with its own backward
// (roi_align.cc). RoiAlignReference computes the same with grid_sample (the test oracle).
// Why our own operators rather than torchvision's compiled _C library: LibTorch 1.13 here has no
// torchvision C++ package; loading Debian's python-extension .so would tie the binary to a Python
// ABI and a matching torchvision build. Both ops are autograd-differentiable through LibTorch.
#pragma once

#include <torch/torch.h>

namespace skysweep::detect {

// features [1, C, H, W]; boxes [R, 4] float (x0, y0, x1, y1) in input pixels; stride S.
// Returns [R, C, P, P].
torch::Tensor RoiMaxPool(const torch::Tensor& features, const torch::Tensor& boxes, int stride,
                         int pool);
// features float32 on the CPU; differentiable in `features` (boxes are constants).
torch::Tensor RoiAlign(const torch::Tensor& features, const torch::Tensor& boxes, int stride,
                       int pool, int sampling);
torch::Tensor RoiAlignReference(const torch::Tensor& features, const torch::Tensor& boxes,
                                int stride, int pool, int sampling);

// Plain-loop RoI max pooling (the test oracle for RoiMaxPool).
torch::Tensor RoiMaxPoolReference(const torch::Tensor& features, const torch::Tensor& boxes,
                                  int stride, int pool);

}  // namespace skysweep::detect
