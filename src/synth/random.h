// Portable deterministic randomness for the synth module: SplitMix64 streams, integer hashes and
// 2D value noise. std:: distributions are implementation-defined, so none are used: the same seed
// gives the same town and pixels with any standard library and any thread count.
#pragma once

#include <cmath>
#include <cstdint>

namespace skysweep::synth::internal {

inline std::uint64_t Mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

inline std::uint32_t Hash32(std::uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352dU;
  x ^= x >> 15;
  x *= 0x846ca68bU;
  x ^= x >> 16;
  return x;
}
inline std::uint32_t Hash2(std::int32_t x, std::int32_t y, std::uint32_t seed) {
  return Hash32(static_cast<std::uint32_t>(x) * 0x8da6b343U ^
                static_cast<std::uint32_t>(y) * 0xd8163841U ^ Hash32(seed));
}
// Uniform in [0, 1).
inline float HashToUnit(std::uint32_t h) {
  return static_cast<float>(h >> 8) * (1.0f / 16777216.0f);
}

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(Mix64(seed + 0x9e3779b97f4a7c15ULL)) {}
  std::uint64_t Next() {
    state_ += 0x9e3779b97f4a7c15ULL;
    return Mix64(state_);
  }
  double Uniform() { return static_cast<double>(Next() >> 11) * (1.0 / 9007199254740992.0); }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Integer in [lo, hi].
  int UniformInt(int lo, int hi) {
    return lo + static_cast<int>(Next() % static_cast<std::uint64_t>(hi - lo + 1));
  }
  bool Bernoulli(double p) { return Uniform() < p; }
  std::uint32_t Seed32() { return static_cast<std::uint32_t>(Next() >> 32); }

 private:
  std::uint64_t state_;
};

// Value noise in [0, 1) on the integer lattice with smoothstep interpolation.
inline float ValueNoise(float x, float y, std::uint32_t seed) {
  const float fx = std::floor(x), fy = std::floor(y);
  const std::int32_t ix = static_cast<std::int32_t>(fx), iy = static_cast<std::int32_t>(fy);
  float tx = x - fx, ty = y - fy;
  tx = tx * tx * (3.0f - 2.0f * tx);
  ty = ty * ty * (3.0f - 2.0f * ty);
  const float a = HashToUnit(Hash2(ix, iy, seed));
  const float b = HashToUnit(Hash2(ix + 1, iy, seed));
  const float c = HashToUnit(Hash2(ix, iy + 1, seed));
  const float d = HashToUnit(Hash2(ix + 1, iy + 1, seed));
  const float ab = a + (b - a) * tx;
  const float cd = c + (d - c) * tx;
  return ab + (cd - ab) * ty;
}

}  // namespace skysweep::synth::internal
