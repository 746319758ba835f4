// RoI max pooling (Fast R-CNN, Caffe bin rule) and RoIAlign (Mask R-CNN, aligned) in LibTorch.
// See roi_ops.h for the exact mapping. Deviation from Caffe's RoIPool: box edges are continuous
// (floor / ceil instead of round with inclusive ends).
#include "roi_ops.h"

#include <algorithm>
#include <cmath>

namespace skysweep::detect {

namespace {
struct CellRange {
  int x0, y0, x1, y1;
};
CellRange ToCells(const float* b, int stride, int w, int h) {
  CellRange c;
  c.x0 = std::clamp(static_cast<int>(std::floor(b[0] / stride)), 0, w - 1);
  c.y0 = std::clamp(static_cast<int>(std::floor(b[1] / stride)), 0, h - 1);
  c.x1 = std::clamp(static_cast<int>(std::ceil(b[2] / stride)), c.x0 + 1, w);
  c.y1 = std::clamp(static_cast<int>(std::ceil(b[3] / stride)), c.y0 + 1, h);
  return c;
}
}  // namespace

torch::Tensor RoiMaxPool(const torch::Tensor& features, const torch::Tensor& boxes, int stride,
                         int pool) {
  TORCH_CHECK(features.dim() == 4 && features.size(0) == 1,
              "RoiMaxPool: features must be [1, C, H, W]");
  const int h = static_cast<int>(features.size(2)), w = static_cast<int>(features.size(3));
  const torch::Tensor b = boxes.to(torch::kCPU, torch::kFloat).contiguous();
  const int r = static_cast<int>(b.size(0));
  if (r == 0) return torch::zeros({0, features.size(1), pool, pool}, features.options());
  std::vector<torch::Tensor> out;
  out.reserve(r);
  const float* p = b.data_ptr<float>();
  for (int i = 0; i < r; ++i) {
    const CellRange c = ToCells(p + 4 * i, stride, w, h);
    const torch::Tensor crop =
        features.index({0, torch::indexing::Slice(), torch::indexing::Slice(c.y0, c.y1),
                        torch::indexing::Slice(c.x0, c.x1)});
    out.push_back(std::get<0>(torch::adaptive_max_pool2d(crop.unsqueeze(0), {pool, pool})));
  }
  return torch::cat(out, 0);
}

torch::Tensor RoiMaxPoolReference(const torch::Tensor& features, const torch::Tensor& boxes,
                                  int stride, int pool) {
  const torch::Tensor f = features.to(torch::kFloat).contiguous();
  const int ch = static_cast<int>(f.size(1)), h = static_cast<int>(f.size(2)),
            w = static_cast<int>(f.size(3));
  const torch::Tensor b = boxes.to(torch::kFloat).contiguous();
  const int r = static_cast<int>(b.size(0));
  torch::Tensor out = torch::empty({r, ch, pool, pool});
  auto fa = f.accessor<float, 4>();
  auto oa = out.accessor<float, 4>();
  const float* p = b.data_ptr<float>();
  for (int i = 0; i < r; ++i) {
    const CellRange c = ToCells(p + 4 * i, stride, w, h);
    const int lw = c.x1 - c.x0, lh = c.y1 - c.y0;
    for (int k = 0; k < ch; ++k)
      for (int py = 0; py < pool; ++py)
        for (int px = 0; px < pool; ++px) {
          const int ys = c.y0 + (py * lh) / pool, ye = c.y0 + ((py + 1) * lh + pool - 1) / pool;
          const int xs = c.x0 + (px * lw) / pool, xe = c.x0 + ((px + 1) * lw + pool - 1) / pool;
          float m = -INFINITY;
          for (int y = ys; y < ye; ++y)
            for (int x = xs; x < xe; ++x) m = std::max(m, fa[0][k][y][x]);
          oa[i][k][py][px] = m;
        }
  }
  return out;
}

torch::Tensor RoiAlignReference(const torch::Tensor& features, const torch::Tensor& boxes,
                                int stride, int pool, int sampling) {
  TORCH_CHECK(features.dim() == 4 && features.size(0) == 1,
              "RoiAlignReference: features must be [1, C, H, W]");
  const int64_t ch = features.size(1), h = features.size(2), w = features.size(3);
  const int64_t r = boxes.size(0);
  if (r == 0) return torch::zeros({0, ch, pool, pool}, features.options());
  const int n = pool * sampling;
  const torch::Tensor b =
      boxes.to(features.device(), torch::kFloat) / static_cast<float>(stride);  // feature units
  // Sample offsets (k + 0.5) / n of the box side, k = 0..n-1.
  const torch::Tensor t = (torch::arange(n, features.options()) + 0.5) / n;
  const torch::Tensor x =
      b.select(1, 0).unsqueeze(1) +
      t.unsqueeze(0) * (b.select(1, 2) - b.select(1, 0)).clamp_min(1e-3).unsqueeze(1);
  const torch::Tensor y =
      b.select(1, 1).unsqueeze(1) +
      t.unsqueeze(0) * (b.select(1, 3) - b.select(1, 1)).clamp_min(1e-3).unsqueeze(1);
  // grid_sample, align_corners = false: normalised -1 is the left edge of cell 0.
  const torch::Tensor gx = (2.0 * x / w - 1.0).view({r, 1, n}).expand({r, n, n});
  const torch::Tensor gy = (2.0 * y / h - 1.0).view({r, n, 1}).expand({r, n, n});
  const torch::Tensor grid = torch::stack({gx, gy}, -1).reshape({1, r * n, n, 2});
  const torch::Tensor sampled =
      torch::grid_sampler(features, grid, /*bilinear*/ 0, /*border*/ 1, false);
  // [1, C, R n, n] -> [R, C, n, n] -> average s x s blocks.
  const torch::Tensor s = sampled.view({ch, r, n, n}).permute({1, 0, 2, 3});
  return torch::avg_pool2d(s, {sampling, sampling});
}

}  // namespace skysweep::detect
