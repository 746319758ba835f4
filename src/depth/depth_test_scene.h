// Test-only synthetic bundle: a textured background plane at z = 10 m and a fronto-parallel
// square at z = 8 m in front of it, seen by five cameras translated along x (ref in the middle).
// Images are rendered by ray casting each pixel centre, so they follow camera.h exactly.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>

#include "skysweep/core/bundle.h"

namespace skysweep::depth::testing {

inline double Hash01(int i, int j) {
  std::uint32_t h =
      static_cast<std::uint32_t>(i) * 73856093u ^ static_cast<std::uint32_t>(j) * 19349663u;
  h ^= h >> 13;
  h *= 0x5bd1e995u;
  h ^= h >> 15;
  return (h & 0xFFFFFF) / double(0xFFFFFF);
}

inline double ValueNoise(double x, double y) {
  const double fx = std::floor(x), fy = std::floor(y);
  const int i = static_cast<int>(fx), j = static_cast<int>(fy);
  const double a = x - fx, b = y - fy;
  return (1 - a) * (1 - b) * Hash01(i, j) + a * (1 - b) * Hash01(i + 1, j) +
         (1 - a) * b * Hash01(i, j + 1) + a * b * Hash01(i + 1, j + 1);
}

inline double Texture(double X, double Y, int surface) {
  const double s = surface * 17.0;
  return 128 + 70 * (ValueNoise(X / 0.07 + s, Y / 0.07) - 0.5) +
         40 * std::sin(3.1 * X + 1.3 * Y + s) * std::cos(2.3 * Y - 0.7 * X);
}

struct SceneSpec {
  int width = 320, height = 240;
  double f = 400;
  double baseline = 0.5;
  double z_back = 10.0, z_front = 8.0;
  double sq_x0 = -1.2, sq_x1 = 1.0, sq_y0 = -0.9, sq_y1 = 0.7;  // square extent (world x, y)
};

// z-depth of the scene along the ray of continuous pixel (u, v) of a camera centred at (cx_w, 0,
// 0).
inline double SceneDepth(const SceneSpec& s, const Camera& cam, double u, double v, int* surface) {
  const Vector3d r = cam.BackProjectToCamera(Vector2d(u, v), 1.0);
  const double X = cam.C().x() + r.x() * s.z_front, Y = r.y() * s.z_front;
  if (X >= s.sq_x0 && X < s.sq_x1 && Y >= s.sq_y0 && Y < s.sq_y1) {
    *surface = 1;
    return s.z_front;
  }
  *surface = 0;
  return s.z_back;
}

// A bundle with the images its views point into. Movable (the pixel buffers move along), not
// copyable.
struct OwnedBundle {
  OwnedBundle() = default;
  OwnedBundle(OwnedBundle&&) = default;
  OwnedBundle& operator=(OwnedBundle&&) = default;
  OwnedBundle(const OwnedBundle&) = delete;
  std::array<ImageU8, 5> images;  // reference, matching 0..3
  Bundle bundle;
};

inline BundleView RenderView(const SceneSpec& s, double centre_x, const std::string& name,
                             ImageU8* image) {
  BundleView view;
  view.name = name;
  view.camera = Camera::FromIntrinsics(s.f, s.f, s.width / 2.0, s.height / 2.0, s.width, s.height,
                                       Matrix3d::Identity(), Vector3d(centre_x, 0, 0));
  image->Reset(s.width, s.height, 1);
  for (int y = 0; y < s.height; ++y) {
    for (int x = 0; x < s.width; ++x) {
      int surface = 0;
      const double z = SceneDepth(s, view.camera, x + 0.5, y + 0.5, &surface);
      const Vector3d X = view.camera.BackProject(Vector2d(x + 0.5, y + 0.5), z);
      const double t = Texture(X.x(), X.y(), surface);
      (*image)(x, y) = static_cast<std::uint8_t>(std::clamp(std::lround(t), 0L, 255L));
    }
  }
  view.image = image->view();
  return view;
}

inline OwnedBundle RenderBundle(const SceneSpec& s) {
  OwnedBundle b;
  b.bundle.reference = RenderView(s, 0.0, "ref", &b.images[0]);
  const double offsets[4] = {-2, -1, 1, 2};
  const char* names[4] = {"m0", "m1", "m2", "m3"};
  for (int v = 0; v < 4; ++v) {
    b.bundle.matching[v] = RenderView(s, offsets[v] * s.baseline, names[v], &b.images[v + 1]);
  }
  return b;
}

// Ground-truth z-depth of the reference at processing camera `cam` (pixel centres).
inline ImageF32 GroundTruth(const SceneSpec& s, const Camera& cam) {
  ImageF32 gt(cam.width(), cam.height());
  for (int y = 0; y < cam.height(); ++y) {
    for (int x = 0; x < cam.width(); ++x) {
      int surface = 0;
      gt(x, y) = static_cast<float>(SceneDepth(s, cam, x + 0.5, y + 0.5, &surface));
    }
  }
  return gt;
}

}  // namespace skysweep::depth::testing
