// Scan conversion of screen-space triangles at pixel centres (half-space edge functions, double
// precision). Shared edges are covered by both triangles (inclusive test), so closed meshes have
// no cracks; the caller's depth test picks one. The attribute `key` is interpolated linearly in
// screen space (exact for 1/z of a perspective projection and for orthographic depth).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace skysweep::synth::internal {

struct ScreenTriangle {
  double x[3], y[3];  // continuous pixel coordinates
  double key[3];      // interpolated attribute (1/z or depth)
  std::int32_t id = -1;
  int row0 = 0, row1 = 0;  // pixel rows possibly covered [row0, row1)
};

// Computes the rows a triangle may cover within [0, height) (pixel centre y + 0.5 inside).
inline void SetRowRange(ScreenTriangle* t, int height) {
  const double ymin = std::min({t->y[0], t->y[1], t->y[2]});
  const double ymax = std::max({t->y[0], t->y[1], t->y[2]});
  t->row0 = static_cast<int>(std::max(0.0, std::ceil(ymin - 0.5)));
  t->row1 = static_cast<int>(std::min(static_cast<double>(height), std::floor(ymax - 0.5) + 1.0));
}

// Clips the camera-frame triangle p[0..2] to z >= near (Sutherland-Hodgman): writes the 0, 3 or 4
// vertices of the clipped polygon to poly (in order) and returns their count.
template <typename Vec3>
inline int ClipToNearPlane(const Vec3 (&p)[3], double near, Vec3 (&poly)[4]) {
  int in_front = 0;
  for (int v = 0; v < 3; ++v) in_front += p[v].z() >= near;
  if (in_front == 0) return 0;
  if (in_front == 3) {
    for (int v = 0; v < 3; ++v) poly[v] = p[v];
    return 3;
  }
  int m = 0;
  for (int v = 0; v < 3; ++v) {
    const Vec3& a = p[v];
    const Vec3& b = p[(v + 1) % 3];
    const bool ain = a.z() >= near, bin = b.z() >= near;
    if (ain) poly[m++] = a;
    if (ain != bin) poly[m++] = a + (near - a.z()) / (b.z() - a.z()) * (b - a);
  }
  return m;
}

// Calls fn(x, y, key) for every pixel (x, y) of rows [row0, row1) and columns [0, width) whose
// centre (x + 0.5, y + 0.5) lies inside or on the triangle.
template <typename Fn>
inline void RasterizeTriangle(const ScreenTriangle& t, int row0, int row1, int width, Fn&& fn) {
  const double area = (t.x[1] - t.x[0]) * (t.y[2] - t.y[0]) - (t.x[2] - t.x[0]) * (t.y[1] - t.y[0]);
  if (!(std::abs(area) > 1e-12)) return;
  const double inv_area = 1.0 / area;
  const double xmin = std::min({t.x[0], t.x[1], t.x[2]});
  const double xmax = std::max({t.x[0], t.x[1], t.x[2]});
  const int c0 = static_cast<int>(std::max(0.0, std::ceil(xmin - 0.5)));
  const int c1 =
      static_cast<int>(std::min(static_cast<double>(width), std::floor(xmax - 0.5) + 1.0));
  row0 = std::max(row0, t.row0);
  row1 = std::min(row1, t.row1);
  if (c0 >= c1 || row0 >= row1) return;
  // Edge k is opposite vertex k: w_k(x, y) = barycentric weight of vertex k (times area).
  double a[3], b[3], c[3];
  for (int k = 0; k < 3; ++k) {
    const int i = (k + 1) % 3, j = (k + 2) % 3;
    a[k] = (t.y[i] - t.y[j]) * inv_area;
    b[k] = (t.x[j] - t.x[i]) * inv_area;
    c[k] = (t.x[i] * t.y[j] - t.x[j] * t.y[i]) * inv_area;
  }
  const double eps = -1e-9;
  for (int y = row0; y < row1; ++y) {
    const double py = y + 0.5;
    // Solve the column interval where all three weights are >= 0 (a row is convex).
    double lo = c0, hi = c1 - 1;
    bool empty = false;
    for (int k = 0; k < 3 && !empty; ++k) {
      const double base = b[k] * py + c[k];  // w_k = a[k] * px + base, px = x + 0.5
      if (a[k] > 0) {
        lo = std::max(lo, std::ceil((eps - base) / a[k] - 0.5));
      } else if (a[k] < 0) {
        hi = std::min(hi, std::floor((eps - base) / a[k] - 0.5));
      } else if (base < eps) {
        empty = true;
      }
    }
    if (empty || lo > hi) continue;
    const int x0 = static_cast<int>(lo), x1 = static_cast<int>(hi);
    const double kx = a[0] * t.key[0] + a[1] * t.key[1] + a[2] * t.key[2];
    double key = (b[0] * py + c[0]) * t.key[0] + (b[1] * py + c[1]) * t.key[1] +
                 (b[2] * py + c[2]) * t.key[2] + kx * (x0 + 0.5);
    for (int x = x0; x <= x1; ++x) {
      fn(x, y, key);
      key += kx;
    }
  }
}

}  // namespace skysweep::synth::internal
