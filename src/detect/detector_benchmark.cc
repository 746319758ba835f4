// Inference time of the detector at 960x540 (the paper's use: one oblique frame) on 2 threads:
// ResNet-18 C4 (the shipped CPU default) and VGG-16 (the paper's backbone) side by side, plus the
// ratio. Random weights: the network cost does not depend on the weight values except through the
// number of proposals, which is fixed by rpn_post_nms_test.
//   build-detect/.../detector_benchmark [--benchmark_repetitions=3]
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <random>

#include "skysweep/core/timer.h"
#include "skysweep/detect/detector.h"

namespace skysweep::detect {
namespace {

ImageU8 TestImage() {
  ImageU8 im(960, 540, 3);
  std::mt19937 rng(1);
  for (int y = 0; y < 540; ++y)
    for (int x = 0; x < 960; ++x)
      for (int c = 0; c < 3; ++c) im(x, y, c) = static_cast<std::uint8_t>(((x / 40 + y / 30) % 3) * 60 + rng() % 40);
  return im;
}

double RunOnce(const Detector& d, const ImageU8& im, const DetectOptions& o) {
  Timer t;
  benchmark::DoNotOptimize(d.Detect(im.view(), o));
  return t.ElapsedSeconds();
}

void BM_Detect(benchmark::State& state, BackboneType backbone, int proposals) {
  DetectorConfig c;
  c.backbone = backbone;
  const char* model = std::getenv("SKYSWEEP_DETECT_MODEL");
  std::unique_ptr<Detector> d;
  if (model != nullptr && backbone == BackboneType::kResNet18) {
    d = Detector::Load(model);
  } else {
    d = Detector::Create(c, 1);
  }
  const ImageU8 im = TestImage();
  DetectOptions o;
  o.num_threads = 2;
  o.score_threshold = 0.0f;
  o.max_proposals = proposals;
  RunOnce(*d, im, o);  // warm-up (allocator, oneDNN primitive cache)
  for (auto _ : state) RunOnce(*d, im, o);
  state.counters["proposals"] = proposals > 0 ? proposals : d->config().rpn_post_nms_test;
}

void BM_Ratio(benchmark::State& state) {
  DetectorConfig r, v;
  v.backbone = BackboneType::kVgg16;
  auto dr = Detector::Create(r, 1), dv = Detector::Create(v, 1);
  const ImageU8 im = TestImage();
  DetectOptions o;
  o.num_threads = 2;
  RunOnce(*dr, im, o);
  RunOnce(*dv, im, o);
  double tr = 0, tv = 0;
  for (auto _ : state) {
    tr = RunOnce(*dr, im, o);
    tv = RunOnce(*dv, im, o);
  }
  state.counters["resnet18_s"] = tr;
  state.counters["vgg16_s"] = tv;
  state.counters["vgg16_over_resnet18"] = tv / tr;
}

BENCHMARK_CAPTURE(BM_Detect, resnet18_960x540, BackboneType::kResNet18, 0)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK_CAPTURE(BM_Detect, resnet18_960x540_30proposals, BackboneType::kResNet18, 30)
    ->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK_CAPTURE(BM_Detect, vgg16_960x540, BackboneType::kVgg16, 0)->Unit(benchmark::kMillisecond)->Iterations(2);
BENCHMARK(BM_Ratio)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace
}  // namespace skysweep::detect

BENCHMARK_MAIN();
