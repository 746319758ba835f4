// Renderer speed: a 1920x1080 frame (target <= 2 s on one core), with its stage parts
// (town generation, renderer setup with the shadow map). Peer: OpenCV has no rasteriser to
// compare with, so the ratio printed is against the 2 s budget.
#include <benchmark/benchmark.h>

#include <chrono>
#include <ctime>

#include "skysweep/core/parallel.h"
#include "skysweep/synth/synth.h"

namespace skysweep::synth {
namespace {

void BM_GenerateTown(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(GenerateTown({}, 7).triangles.size());
}
BENCHMARK(BM_GenerateTown)->Unit(benchmark::kMillisecond);

void BM_CreateRenderer(benchmark::State& state) {
  const Town town = GenerateTown({}, 7);
  RenderOptions ro;
  ro.num_threads = 1;
  for (auto _ : state) benchmark::DoNotOptimize(Renderer::Create(town, ro));
}
BENCHMARK(BM_CreateRenderer)->Unit(benchmark::kMillisecond);

// Args: off-nadir degrees, distance m, supersampling.
void BM_Render1080p(benchmark::State& state) {
  const Town town = GenerateTown({}, 7);
  RenderOptions ro;
  ro.num_threads = 1;
  ro.supersampling = static_cast<int>(state.range(2));
  const auto renderer = Renderer::Create(town, ro);
  const Camera cam =
      LookAtCamera(1920, 1080, 60, Vector3d(0, 0, 0), static_cast<double>(state.range(1)),
                   static_cast<double>(state.range(0)), 30);
  // Process CPU time: on a shared machine the single-core cost, independent of other load.
  double cpu_seconds = 0;
  for (auto _ : state) {
    timespec t0, t1;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t0);
    benchmark::DoNotOptimize(renderer->Render(cam).image.data());
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t1);
    cpu_seconds += (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec);
  }
  state.counters["cpu_s"] = cpu_seconds / state.iterations();
  state.counters["ratio_to_2s_budget"] = (cpu_seconds / state.iterations()) / 2.0;  // < 1: within
}
BENCHMARK(BM_Render1080p)
    ->Args({0, 100, 2})
    ->Args({30, 200, 2})
    ->Args({60, 300, 2})
    ->Args({60, 300, 1})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3)
    ->UseRealTime();

}  // namespace
}  // namespace skysweep::synth

BENCHMARK_MAIN();
