// RoIAlign (He et al. 2017, "aligned" half-pixel mapping) as a direct channels-last loop with its
// own backward: the forward is what every detection pays, the backward what every training step
// pays. Sampling matches RoiAlignReference (grid_sample, border clamping) exactly and, for boxes
// inside the feature map, torchvision.ops.roi_align(aligned=True, sampling_ratio=s).
//
// Layout: the level is read as [H, W, C] (one permute per call, a few hundred kB), so each of the
// 4 bilinear taps of a sample is a contiguous run of C floats that the compiler vectorises.
#include <ATen/Parallel.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "roi_ops.h"

namespace skysweep::detect {
namespace {

// One sample position along one axis: the two taps and their weights (border clamping).
struct Tap {
  int lo, hi;
  float w_lo, w_hi;
};

Tap MakeTap(float u, int size) {
  u = std::clamp(u, 0.0f, static_cast<float>(size - 1));
  const int lo = static_cast<int>(u);
  const int hi = std::min(lo + 1, size - 1);
  const float f = u - static_cast<float>(lo);
  return {lo, hi, 1.0f - f, f};
}

// The n = pool * sampling taps of box `b` (input pixels) along x and y of a level with `stride`:
// sample k sits at (k + 0.5) / n of the box side, in cell coordinates whose cell i has its centre
// at i (hence the -0.5 of the aligned mapping).
void BoxTaps(const float* b, int stride, int n, int w, int h, std::vector<Tap>* tx,
             std::vector<Tap>* ty) {
  const float inv = 1.0f / static_cast<float>(stride);
  const float x0 = b[0] * inv, y0 = b[1] * inv;
  const float bw = std::max(b[2] * inv - x0, 1e-3f), bh = std::max(b[3] * inv - y0, 1e-3f);
  tx->resize(n);
  ty->resize(n);
  for (int k = 0; k < n; ++k) {
    const float t = (static_cast<float>(k) + 0.5f) / static_cast<float>(n);
    (*tx)[k] = MakeTap(x0 + t * bw - 0.5f, w);
    (*ty)[k] = MakeTap(y0 + t * bh - 0.5f, h);
  }
}

// Calls visit(cell, weight) for the 4 bilinear taps of each of the s x s samples of bin (py, px):
// cell = y * width + x, weights summing to 1 over the bin.
template <typename Visit>
void ForEachBinTap(const std::vector<Tap>& tx, const std::vector<Tap>& ty, int py, int px,
                   int sampling, int64_t width, Visit&& visit) {
  const float norm = 1.0f / static_cast<float>(sampling * sampling);
  for (int sy = 0; sy < sampling; ++sy) {
    const Tap& a = ty[py * sampling + sy];
    for (int sx = 0; sx < sampling; ++sx) {
      const Tap& b = tx[px * sampling + sx];
      const int ys[2] = {a.lo, a.hi}, xs[2] = {b.lo, b.hi};
      const float wy[2] = {a.w_lo, a.w_hi}, wx[2] = {b.w_lo, b.w_hi};
      for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 2; ++j) visit(ys[i] * width + xs[j], wy[i] * wx[j] * norm);
    }
  }
}

struct AlignShape {
  int64_t channels, height, width;
  int stride, pool, sampling;
};

// features [H, W, C] contiguous; boxes [R, 4]; out [R, C, P, P].
void AlignForward(const float* features, const float* boxes, int64_t rois, const AlignShape& s,
                  float* out) {
  const int n = s.pool * s.sampling;
  const int64_t c_count = s.channels, bins = static_cast<int64_t>(s.pool) * s.pool;
  at::parallel_for(0, rois, 1, [&](int64_t begin, int64_t end) {
    std::vector<Tap> tx, ty;
    std::vector<float> acc(c_count);
    for (int64_t r = begin; r < end; ++r) {
      BoxTaps(boxes + 4 * r, s.stride, n, static_cast<int>(s.width), static_cast<int>(s.height),
              &tx, &ty);
      float* o = out + r * c_count * bins;
      for (int py = 0; py < s.pool; ++py)
        for (int px = 0; px < s.pool; ++px) {
          std::fill(acc.begin(), acc.end(), 0.0f);
          ForEachBinTap(tx, ty, py, px, s.sampling, s.width, [&](int64_t cell, float w) {
            const float* f = features + cell * c_count;
            for (int64_t c = 0; c < c_count; ++c) acc[c] += w * f[c];
          });
          const int64_t bin = py * s.pool + px;
          for (int64_t c = 0; c < c_count; ++c) o[c * bins + bin] = acc[c];
        }
    }
  });
}

// grad_out [R, C, P, P] -> grad [H, W, C] (zeroed by the caller). Threads own channel ranges,
// so no two write the same float.
void AlignBackward(const float* grad_out, const float* boxes, int64_t rois, const AlignShape& s,
                   float* grad) {
  const int n = s.pool * s.sampling;
  const int64_t c_count = s.channels, bins = static_cast<int64_t>(s.pool) * s.pool;
  const int64_t grain = std::max<int64_t>(8, c_count / std::max(1, at::get_num_threads()));
  at::parallel_for(0, c_count, grain, [&](int64_t c0, int64_t c1) {
    std::vector<Tap> tx, ty;
    std::vector<float> g(c1 - c0);
    for (int64_t r = 0; r < rois; ++r) {
      BoxTaps(boxes + 4 * r, s.stride, n, static_cast<int>(s.width), static_cast<int>(s.height),
              &tx, &ty);
      const float* go = grad_out + r * c_count * bins;
      for (int py = 0; py < s.pool; ++py)
        for (int px = 0; px < s.pool; ++px) {
          const int64_t bin = py * s.pool + px;
          for (int64_t c = c0; c < c1; ++c) g[c - c0] = go[c * bins + bin];
          ForEachBinTap(tx, ty, py, px, s.sampling, s.width, [&](int64_t cell, float w) {
            float* d = grad + cell * c_count;
            for (int64_t c = c0; c < c1; ++c) d[c] += w * g[c - c0];
          });
        }
    }
  });
}

class RoiAlignFunction : public torch::autograd::Function<RoiAlignFunction> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& features,
                               const torch::Tensor& boxes, int64_t stride, int64_t pool,
                               int64_t sampling) {
    const AlignShape s{features.size(1),       features.size(2),
                       features.size(3),       static_cast<int>(stride),
                       static_cast<int>(pool), static_cast<int>(sampling)};
    const torch::Tensor hwc = features[0].permute({1, 2, 0}).contiguous();
    const torch::Tensor b = boxes.detach().to(torch::kFloat).contiguous();
    torch::Tensor out = torch::empty({b.size(0), s.channels, pool, pool}, features.options());
    AlignForward(hwc.data_ptr<float>(), b.data_ptr<float>(), b.size(0), s, out.data_ptr<float>());
    ctx->save_for_backward({b});
    ctx->saved_data["shape"] =
        std::vector<int64_t>{s.channels, s.height, s.width, stride, pool, sampling};
    return out;
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const torch::Tensor b = ctx->get_saved_variables()[0];
    const std::vector<int64_t> v = ctx->saved_data["shape"].toIntVector();
    const AlignShape s{
        v[0], v[1], v[2], static_cast<int>(v[3]), static_cast<int>(v[4]), static_cast<int>(v[5])};
    const torch::Tensor go = grads[0].contiguous();
    torch::Tensor hwc = torch::zeros({s.height, s.width, s.channels}, go.options());
    AlignBackward(go.data_ptr<float>(), b.data_ptr<float>(), b.size(0), s, hwc.data_ptr<float>());
    const torch::Tensor grad_features = hwc.permute({2, 0, 1}).unsqueeze(0).contiguous();
    return {grad_features, torch::Tensor(), torch::Tensor(), torch::Tensor(), torch::Tensor()};
  }
};

}  // namespace

torch::Tensor RoiAlign(const torch::Tensor& features, const torch::Tensor& boxes, int stride,
                       int pool, int sampling) {
  TORCH_CHECK(features.dim() == 4 && features.size(0) == 1,
              "RoiAlign: features must be [1, C, H, W]");
  TORCH_CHECK(features.scalar_type() == torch::kFloat && features.device().is_cpu(),
              "RoiAlign: features must be float32 on the CPU");
  TORCH_CHECK(boxes.dim() == 2 && boxes.size(1) == 4, "RoiAlign: boxes must be [R, 4]");
  TORCH_CHECK(stride > 0 && pool > 0 && sampling > 0, "RoiAlign: stride, pool, sampling > 0");
  if (boxes.size(0) == 0)
    return torch::zeros({0, features.size(1), pool, pool}, features.options());
  return RoiAlignFunction::apply(features, boxes, stride, pool, sampling);
}

}  // namespace skysweep::detect
