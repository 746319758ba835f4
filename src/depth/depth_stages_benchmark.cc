// Stage benchmarks: each optimized kernel against its scalar reference on the same random input
// (480x270, 128 planes), 1 and 2 threads. Google Benchmark prints the times; the ratio
// reference / optimized is the speed-up of the SIMD + threaded kernel.
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "stages.h"

namespace skysweep::depth {
namespace {

constexpr int kW = 480, kH = 270, kP = 128;

struct Data {
  ImageU8 gray{kW, kH};
  std::array<Image<std::uint64_t>, 5> census;
  WarpTable table;
  CostInput in;
  std::vector<std::uint8_t> cost, mask;
  std::vector<std::uint16_t> sum;
  ImageF32 index{kW, kH}, conf{kW, kH}, depth{kW, kH}, out{kW, kH};
  std::vector<std::uint8_t> refinable = std::vector<std::uint8_t>(kP, 1);
  Data() {
    std::mt19937_64 rng(1);
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) gray(x, y) = static_cast<std::uint8_t>(rng());
    for (auto& c : census) {
      c.Reset(kW, kH);
      CensusReference(gray.view(), c.view());
    }
    table.num_planes = kP;
    for (int v = 0; v < 4; ++v) {
      table.width[v] = kW;
      table.height[v] = kH;
      for (int k = 0; k < 9; ++k) table.h[v][k].resize(kP);
      for (int p = 0; p < kP; ++p) {
        const float hm[9] = {1, 0.01f, (v - 1.5f) * p * 0.3f, 0.001f, 1, 0.1f, 1e-6f, 1e-6f, 1};
        for (int k = 0; k < 9; ++k) table.h[v][k][p] = hm[k];
      }
    }
    in.ref_census = census[0].view();
    for (int v = 0; v < 4; ++v) in.census[v] = census[v + 1].view();
    in.warps = &table;
    cost.resize(static_cast<std::size_t>(kW) * kH * kP);
    sum.resize(cost.size());
    mask.assign(static_cast<std::size_t>(kW) * kH, 0);
    CostVolumeReference(in, PixelRect{0, 0, kW, kH}, cost.data());
    SgmReference(cost.data(), kW, kH, kP, mask.data(), SgmParams{}, sum.data());
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) depth(x, y) = 1.0f + static_cast<float>(rng() % 1000);
  }
};
Data& D() {
  static Data d;
  return d;
}

void BM_CensusReference(benchmark::State& s) {
  for (auto _ : s) CensusReference(D().gray.view(), D().census[0].view());
}
void BM_Census(benchmark::State& s) {
  for (auto _ : s) Census(D().gray.view(), D().census[0].view(), s.range(0));
}
void BM_CostReference(benchmark::State& s) {
  for (auto _ : s) CostVolumeReference(D().in, PixelRect{0, 0, kW, kH}, D().cost.data());
}
void BM_Cost(benchmark::State& s) {
  for (auto _ : s) CostVolume(D().in, PixelRect{0, 0, kW, kH}, D().cost.data(), s.range(0));
}
void BM_SgmReference(benchmark::State& s) {
  for (auto _ : s)
    SgmReference(D().cost.data(), kW, kH, kP, D().mask.data(), SgmParams{}, D().sum.data());
}
void BM_Sgm(benchmark::State& s) {
  SgmScratch scratch;
  for (auto _ : s)
    Sgm(D().cost.data(), kW, kH, kP, D().mask.data(), SgmParams{}, D().sum.data(), &scratch,
        s.range(0));
}
void BM_WtaReference(benchmark::State& s) {
  for (auto _ : s)
    WtaReference(D().sum.data(), kW, kH, kP, D().refinable.data(), true, D().index.view(),
                 D().conf.view());
}
void BM_Wta(benchmark::State& s) {
  for (auto _ : s)
    Wta(D().sum.data(), kW, kH, kP, D().refinable.data(), true, D().index.view(), D().conf.view(),
        s.range(0));
}
void BM_MedianReference(benchmark::State& s) {
  for (auto _ : s) Median3x3Reference(D().depth.view(), D().out.view());
}
void BM_Median(benchmark::State& s) {
  for (auto _ : s) Median3x3(D().depth.view(), D().out.view(), s.range(0));
}

BENCHMARK(BM_CensusReference)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Census)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_CostReference)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);
BENCHMARK(BM_Cost)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_SgmReference)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);
BENCHMARK(BM_Sgm)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_WtaReference)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Wta)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_MedianReference)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Median)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace skysweep::depth

BENCHMARK_MAIN();
