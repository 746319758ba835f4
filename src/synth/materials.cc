// Procedural albedo textures for the synth materials (value noise + regular patterns). Follows
// no particular paper; designed so that every surface carries texture at the 5-20 cm scale that
// dense Census matching at 100-300 m needs, and no surface is a flat colour.
#include "materials.h"

#include <algorithm>
#include <cmath>

#include "random.h"

namespace skysweep::synth::internal {
namespace {

using V3 = Eigen::Vector3f;

inline float Frac(float x) { return x - std::floor(x); }
inline float Noise(float x, float y, std::uint32_t s) { return ValueNoise(x, y, s); }
inline float Cell(int a, int b, std::uint32_t s) { return HashToUnit(Hash2(a, b, s)); }

// Colour from a small palette chosen by seed, with a little per-object jitter.
V3 Pick(const V3* palette, int n, std::uint32_t seed) {
  const V3& c = palette[Hash32(seed) % n];
  const float j = 0.85f + 0.3f * HashToUnit(Hash32(seed ^ 0xabcdu));
  return (c * j).cwiseMin(1.0f);
}

// Two planar coordinates of a 3D point chosen by the dominant normal axis (for objects).
inline void Planar(const SurfacePoint& p, float* a, float* b) {
  const V3 an = p.n.cwiseAbs();
  if (an.z() >= an.x() && an.z() >= an.y()) {
    *a = p.X.x();
    *b = p.X.y();
  } else if (an.x() >= an.y()) {
    *a = p.X.y();
    *b = p.X.z();
  } else {
    *a = p.X.x();
    *b = p.X.z();
  }
}

// Multiplicative detail: coarse blotches and fine grain, mean about 1.
inline float Detail(float a, float b, std::uint32_t s, float coarse_scale, float fine_scale,
                    float coarse_amp, float fine_amp) {
  const float c = Noise(a * coarse_scale, b * coarse_scale, s) - 0.5f;
  const float f = Noise(a * fine_scale, b * fine_scale, s + 7) - 0.5f;
  const float g = Noise(a * fine_scale * 2.7f, b * fine_scale * 2.7f, s + 13) - 0.5f;
  const float m = Noise(a * fine_scale * 0.37f, b * fine_scale * 0.37f, s + 19) - 0.5f;
  return std::max(0.15f, 1.0f + coarse_amp * c + 1.4f * fine_amp * (0.8f * m + f + 0.6f * g));
}

V3 Ground(const SurfacePoint& p) {
  const float x = p.X.x(), y = p.X.y();
  const GroundPatch& g = *p.patch;
  const std::uint32_t s = g.seed;
  switch (g.material) {
    case Material::kGrass: {
      const float d = Detail(x, y, 11, 0.15f, 3.0f, 0.5f, 0.7f);
      const float hue = Noise(x * 0.05f, y * 0.05f, 5);
      return V3(0.07f + 0.05f * hue, 0.16f + 0.04f * hue, 0.04f) * d;
    }
    case Material::kSoil: {
      const float d = Detail(x, y, 21, 0.2f, 4.0f, 0.4f, 0.6f);
      return V3(0.26f, 0.18f, 0.11f) * d;
    }
    case Material::kField: {
      static const V3 kCrops[] = {{0.38f, 0.32f, 0.14f},
                                  {0.14f, 0.24f, 0.06f},
                                  {0.30f, 0.22f, 0.13f},
                                  {0.22f, 0.28f, 0.09f},
                                  {0.45f, 0.40f, 0.22f}};
      const V3 base = Pick(kCrops, 5, s);
      const float across = g.axis == 0 ? y : x, along = g.axis == 0 ? x : y;
      const float rows = 0.7f + 0.3f * std::sin(across * (6.2832f / 0.75f));
      const float d = Detail(along, across, s, 0.08f, 2.5f, 0.35f, 0.5f);
      // Tractor tracks every 18 m.
      const float track = std::abs(Frac(across / 18.0f) - 0.5f) < 0.02f ? 0.75f : 1.0f;
      return base * rows * d * track;
    }
    case Material::kAsphalt:
    case Material::kRoad:
    case Material::kParking: {
      const float d = Detail(x, y, 31, 0.1f, 5.0f, 0.3f, 0.45f);
      V3 c = V3(0.085f, 0.085f, 0.09f) * d;
      if (g.material == Material::kRoad) {
        const float centre =
            g.axis == 0 ? 0.5f * (g.rect.y0 + g.rect.y1) : 0.5f * (g.rect.x0 + g.rect.x1);
        const float across = (g.axis == 0 ? y : x) - centre;
        const float along = g.axis == 0 ? x : y;
        const float half =
            0.5f * ((g.axis == 0) ? (g.rect.y1 - g.rect.y0) : (g.rect.x1 - g.rect.x0));
        bool paint = false;
        if (g.seed == 1) {
          paint = Frac(across / 1.0f) < 0.5f && std::abs(across) < half - 0.5f;  // zebra
        } else {
          paint = (std::abs(across) < 0.08f && Frac(along / 6.0f) < 0.5f) ||
                  std::abs(std::abs(across) - (half - 0.35f)) < 0.08f;
        }
        if (paint) c = V3(0.55f, 0.55f, 0.52f) * (0.9f + 0.2f * Noise(x * 8, y * 8, 3));
        // Wear / patches.
        c *= 0.85f + 0.3f * Noise(x * 0.3f, y * 0.3f, 37);
      } else if (g.material == Material::kParking) {
        const float along = g.axis == 0 ? x : y;
        if (Frac(along / 2.5f) < 0.05f) c = V3(0.5f, 0.5f, 0.48f);
      }
      return c;
    }
    case Material::kSidewalk: {
      const float a = x / 0.5f, b = y / 0.5f;
      const bool grout = Frac(a) < 0.06f || Frac(b) < 0.06f;
      const float tile =
          0.85f + 0.3f * Cell(static_cast<int>(std::floor(a)), static_cast<int>(std::floor(b)), 41);
      const float d = Detail(x, y, 43, 0.3f, 6.0f, 0.2f, 0.3f);
      return V3(0.30f, 0.29f, 0.27f) * (grout ? 0.6f : tile) * d;
    }
    case Material::kPaving:
    default: {
      const float rowf = y / 0.2f;
      const int row = static_cast<int>(std::floor(rowf));
      const float a = x / 0.4f + 0.5f * (row & 1);
      const bool grout = Frac(rowf) < 0.08f || Frac(a) < 0.05f;
      const float stone = 0.8f + 0.4f * Cell(static_cast<int>(std::floor(a)), row, s);
      const float d = Detail(x, y, 47, 0.2f, 5.0f, 0.3f, 0.3f);
      return V3(0.33f, 0.28f, 0.22f) * (grout ? 0.55f : stone) * d;
    }
  }
}

V3 Wall(const SurfacePoint& p) {
  static const V3 kPlaster[] = {{0.62f, 0.58f, 0.50f}, {0.66f, 0.54f, 0.40f},
                                {0.55f, 0.55f, 0.52f}, {0.64f, 0.60f, 0.44f},
                                {0.50f, 0.40f, 0.34f}, {0.70f, 0.68f, 0.64f}};
  static const V3 kBrick[] = {
      {0.38f, 0.16f, 0.09f}, {0.45f, 0.24f, 0.14f}, {0.30f, 0.18f, 0.14f}, {0.50f, 0.36f, 0.24f}};
  static const V3 kConcrete[] = {
      {0.45f, 0.45f, 0.44f}, {0.52f, 0.50f, 0.46f}, {0.38f, 0.38f, 0.40f}};
  float a, b;
  Planar(p, &a, &b);
  V3 wall;
  switch (p.material) {
    case Material::kWallBrick: {
      const float rowf = b / 0.075f;
      const int row = static_cast<int>(std::floor(rowf));
      const float col = a / 0.25f + 0.5f * (row & 1);
      const bool mortar = Frac(rowf) < 0.15f || Frac(col) < 0.06f;
      const float brick = 0.8f + 0.4f * Cell(static_cast<int>(std::floor(col)), row, p.seed);
      wall = Pick(kBrick, 4, p.seed) * (mortar ? 1.3f : brick);
      break;
    }
    case Material::kWallConcrete: {
      const bool joint = Frac(a / 3.0f) < 0.01f || Frac(b / 1.5f) < 0.02f;
      wall = Pick(kConcrete, 3, p.seed) * (joint ? 0.7f : 1.0f);
      break;
    }
    case Material::kWallGlass:
      wall = V3(0.30f, 0.32f, 0.34f);
      break;
    default:
      wall = Pick(kPlaster, 6, p.seed);
  }
  wall *= Detail(a, b, p.seed, 0.4f, 6.0f, 0.25f, 0.35f);
  if (p.v < 0) return wall;  // gable or plain wall
  // Window grid: u = column, v = storey (cell units).
  const float fu = Frac(p.u), fv = Frac(p.v);
  const int cu = static_cast<int>(std::floor(p.u)), cv = static_cast<int>(std::floor(p.v));
  const bool glass = p.material == Material::kWallGlass;
  const float wu0 = glass ? 0.04f : 0.28f, wu1 = glass ? 0.96f : 0.72f;
  const float wv0 = glass ? 0.06f : 0.32f, wv1 = glass ? 0.94f : 0.82f;
  // Doors: ground floor, one in seven columns (houses and blocks).
  if (cv == 0 && !glass && Hash2(cu, 0, p.seed) % 7 == 0) {
    if (fu > 0.3f && fu < 0.7f && fv < 0.75f) {
      const float planks = 0.85f + 0.15f * std::sin(p.u * 60.0f);
      return V3(0.20f, 0.12f, 0.07f) * planks * Detail(a, b, p.seed + 3, 1.0f, 8.0f, 0.2f, 0.3f);
    }
    return wall;
  }
  if (fu > wu0 && fu < wu1 && fv > wv0 && fv < wv1) {
    const float frame = 0.03f;
    if (fu < wu0 + frame || fu > wu1 - frame || fv < wv0 + frame * 1.5f || fv > wv1 - frame * 1.5f)
      return V3(0.62f, 0.62f, 0.60f);  // frame
    // Glass: dark, per-window brightness (curtains, reflections), a mullion in the middle.
    if (!glass && std::abs(fu - 0.5f) < 0.012f) return V3(0.55f, 0.55f, 0.53f);
    const float lit = Cell(cu, cv, p.seed + 17);
    const float grad = 0.8f + 0.4f * (fv - wv0) / (wv1 - wv0);
    return V3(0.05f + 0.10f * lit, 0.07f + 0.10f * lit, 0.09f + 0.12f * lit) * grad *
           Detail(a, b, p.seed + 5, 2.0f, 10.0f, 0.3f, 0.2f);
  }
  // Sills and storey bands.
  if (fv > 0.26f && fv <= wv0 && fu > wu0 - 0.03f && fu < wu1 + 0.03f) return wall * 1.25f;
  return wall;
}

V3 Roof(const SurfacePoint& p) {
  switch (p.material) {
    case Material::kRoofTiles: {
      static const V3 kTiles[] = {{0.34f, 0.11f, 0.06f},
                                  {0.26f, 0.09f, 0.06f},
                                  {0.10f, 0.10f, 0.11f},
                                  {0.20f, 0.12f, 0.08f},
                                  {0.40f, 0.17f, 0.08f}};
      const float rowf = p.v / 0.32f;
      const int row = static_cast<int>(std::floor(rowf));
      const float col = p.u / 0.22f + 0.5f * (row & 1);
      const float tile = 0.8f + 0.35f * Cell(static_cast<int>(std::floor(col)), row, p.seed);
      const float shade = 0.75f + 0.35f * Frac(rowf);  // overlap shading
      const float d = Detail(p.u, p.v, p.seed, 0.25f, 4.0f, 0.35f, 0.2f);
      return Pick(kTiles, 5, p.seed) * tile * shade * d;
    }
    case Material::kRoofMetal: {
      static const V3 kMetal[] = {
          {0.30f, 0.31f, 0.32f}, {0.16f, 0.25f, 0.20f}, {0.35f, 0.20f, 0.15f}};
      float a, b;
      Planar(p, &a, &b);
      const bool seam = Frac(p.u / 0.5f) < 0.08f;
      return Pick(kMetal, 3, p.seed) * (seam ? 1.3f : 1.0f) *
             Detail(a, b, p.seed, 0.3f, 6.0f, 0.3f, 0.3f);
    }
    case Material::kRoofGravel:
    default: {
      static const V3 kGravel[] = {
          {0.30f, 0.29f, 0.27f}, {0.22f, 0.22f, 0.23f}, {0.36f, 0.33f, 0.28f}};
      // Bitumen patches and a parapet-like border darkening.
      const float d = Detail(p.X.x(), p.X.y(), p.seed, 0.2f, 7.0f, 0.6f, 0.6f);
      const float joints =
          (Frac(p.X.x() / 4.0f) < 0.015f || Frac(p.X.y() / 4.0f) < 0.015f) ? 0.7f : 1.0f;
      return Pick(kGravel, 3, p.seed) * d * joints;
    }
  }
}

V3 Object(const SurfacePoint& p) {
  float a, b;
  Planar(p, &a, &b);
  switch (p.material) {
    case Material::kBalcony:
      return V3(0.58f, 0.57f, 0.55f) * Detail(a, b, p.seed, 0.5f, 8.0f, 0.2f, 0.4f);
    case Material::kCar: {
      static const V3 kCars[] = {{0.60f, 0.60f, 0.60f}, {0.05f, 0.05f, 0.05f},
                                 {0.50f, 0.05f, 0.04f}, {0.08f, 0.12f, 0.35f},
                                 {0.70f, 0.70f, 0.68f}, {0.30f, 0.30f, 0.32f},
                                 {0.55f, 0.45f, 0.10f}, {0.10f, 0.25f, 0.12f}};
      return Pick(kCars, 8, p.seed) * Detail(a, b, p.seed, 1.0f, 12.0f, 0.1f, 0.15f);
    }
    case Material::kCarGlass:
      return V3(0.04f, 0.05f, 0.06f) * Detail(a, b, p.seed, 1.0f, 12.0f, 0.3f, 0.3f);
    case Material::kTreeCrown: {
      const float d = Detail(a + p.X.z(), b - p.X.z(), p.seed, 0.8f, 4.0f, 0.6f, 1.0f);
      const float hue = HashToUnit(Hash32(p.seed));
      return V3(0.05f + 0.04f * hue, 0.11f + 0.05f * hue, 0.03f) * std::max(0.2f, d);
    }
    case Material::kTrunk:
      return V3(0.14f, 0.10f, 0.07f) * Detail(a, b, p.seed, 1.0f, 10.0f, 0.2f, 0.3f);
    case Material::kHedge:
    default: {
      const float d = Detail(a + p.X.z(), b - p.X.z(), p.seed, 1.0f, 6.0f, 0.5f, 0.9f);
      return V3(0.05f, 0.13f, 0.04f) * std::max(0.2f, d);
    }
  }
}

}  // namespace

Eigen::Vector3f Albedo(const SurfacePoint& p) {
  V3 c;
  if (p.patch != nullptr) {
    c = Ground(p);
  } else {
    switch (p.material) {
      case Material::kWallPlaster:
      case Material::kWallBrick:
      case Material::kWallConcrete:
      case Material::kWallGlass:
        c = Wall(p);
        break;
      case Material::kRoofTiles:
      case Material::kRoofGravel:
      case Material::kRoofMetal:
        c = Roof(p);
        break;
      default:
        c = Object(p);
    }
  }
  return c.cwiseMax(0.0f).cwiseMin(1.0f);
}

}  // namespace skysweep::synth::internal
