// Inference time of the detector on a 960x540 frame (the paper's use: one oblique frame) on 2
// threads: the MobileNetV3-FPN default (at the model's input size and at full frame size, 300 and
// 1000 proposals), ResNet-18 C4 and VGG-16 (the paper's backbone). Random weights unless
// SKYSWEEP_DETECT_MODEL names a model file (its backbone's rows then use it): the network cost
// does not depend on the weight values except through the number of proposals, fixed by
// max_proposals. bench/detector_vs_torchvision.py runs torchvision's peer in the same run.
//   build/src/detect/detector_benchmark [--benchmark_filter=MobileNet]
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

#include "detector_impl.h"
#include "faster_rcnn.h"
#include "skysweep/core/allocator.h"
#include "skysweep/core/timer.h"
#include "skysweep/detect/detector.h"
#include "skysweep/io/image_io.h"

namespace skysweep::detect {
namespace {

ImageU8 TestImage() {
  ImageU8 im(960, 540, 3);
  std::mt19937 rng(1);
  for (int y = 0; y < 540; ++y)
    for (int x = 0; x < 960; ++x)
      for (int c = 0; c < 3; ++c)
        im(x, y, c) = static_cast<std::uint8_t>(((x / 40 + y / 30) % 3) * 60 + rng() % 40);
  return im;
}

double RunOnce(const Detector& d, const ImageU8& im, const DetectOptions& o) {
  Timer t;
  benchmark::DoNotOptimize(d.Detect(im.view(), o));
  return t.ElapsedSeconds();
}

// The configuration of the shipped MobileNetV3 model (models/building_mobilenetv3_train.json).
DetectorConfig MobileNetConfig() {
  DetectorConfig c;
  c.backbone = BackboneType::kMobileNetV3Large075;
  c.anchors.stride = 8;
  c.anchors.scales = {2, 4, 8};
  c.roi_pool = RoiPoolType::kAlign;
  c.input_long_side = 768;
  c.rpn_pre_nms_test = 1000;
  c.rpn_post_nms_test = 300;
  c.box_head_dim = 256;
  c.mean = {0, 0, 0};
  c.std = {1, 1, 1};
  return c;
}

// masks: outlines of the (at most 100) kept boxes, as torchvision's Mask R-CNN computes masks for
// its 100 detections; the model must have a mask head (SKYSWEEP_DETECT_MODEL, or random weights
// with one).
void BM_Detect(benchmark::State& state, BackboneType backbone, int proposals, double scale = 1.0,
               bool masks = false) {
  DetectorConfig c =
      backbone == BackboneType::kMobileNetV3Large075 ? MobileNetConfig() : DetectorConfig();
  c.backbone = backbone;
  const char* model = std::getenv("SKYSWEEP_DETECT_MODEL");
  std::unique_ptr<Detector> d;
  if (model != nullptr && *model != '\0') d = Detector::Load(model);
  if (masks) c.mask_head = true;
  if (!d || d->config().backbone != backbone || (masks && !d->has_masks()))
    d = Detector::Create(c, 1);
  const ImageU8 im = TestImage();
  DetectOptions o;
  o.num_threads = 2;
  o.score_threshold = 0.0f;
  o.max_proposals = proposals;
  o.scale = scale;
  o.masks = masks;
  o.max_detections = 100;
  RunOnce(*d, im, o);  // warm-up (allocator, oneDNN primitive cache)
  for (auto _ : state) RunOnce(*d, im, o);
  state.counters["proposals"] = proposals > 0 ? proposals : d->config().rpn_post_nms_test;
  state.counters["input_long_side"] = std::lround(960 * d->InputScale(960, 540, o));
}

// Where the time of one MobileNetV3-FPN detection goes (768x432 network input, 300 proposals).
void BM_MobileNetStages(benchmark::State& state) {
  const char* model = std::getenv("SKYSWEEP_DETECT_MODEL");
  std::unique_ptr<Detector> d;
  if (model != nullptr && *model != '\0') d = Detector::Load(model);
  if (!d || d->config().backbone != BackboneType::kMobileNetV3Large075)
    d = Detector::Create(MobileNetConfig(), 1);
  at::set_num_threads(2);
  FasterRcnnImpl& net = *d->impl()->net;
  net.eval();
  ImageU8 small(768, 432, 3);
  const ImageU8 im = TestImage();
  cv::Mat src(540, 960, CV_8UC3, const_cast<std::uint8_t*>(im.data()), im.stride());
  cv::Mat dst(432, 768, CV_8UC3, small.data(), small.stride());
  cv::resize(src, dst, dst.size(), 0, 0, cv::INTER_AREA);
  torch::NoGradGuard no_grad;
  double t_tensor = 0, t_backbone = 0, t_fpn = 0, t_rest = 0;
  for (auto _ : state) {
    Timer t;
    const torch::Tensor x = ImageToTensor(small.view(), d->config());
    t_tensor = t.ElapsedSeconds();
    t.Restart();
    const std::vector<torch::Tensor> c = net.mobilenet()->forward(x);
    t_backbone = t.ElapsedSeconds();
    t.Restart();
    benchmark::DoNotOptimize(net.fpn()->forward(c));
    t_fpn = t.ElapsedSeconds();
    t.Restart();
    benchmark::DoNotOptimize(net.ForwardTest(x, 0.01f, 300));
    t_rest = t.ElapsedSeconds() - t_backbone - t_fpn;  // ForwardTest runs backbone + FPN again
  }
  state.counters["to_tensor_ms"] = t_tensor * 1e3;
  state.counters["backbone_ms"] = t_backbone * 1e3;
  state.counters["fpn_ms"] = t_fpn * 1e3;
  state.counters["rpn_pool_head_ms"] = t_rest * 1e3;
}
BENCHMARK(BM_MobileNetStages)->Unit(benchmark::kMillisecond)->Iterations(3);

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

// scale 0 = the model's input size (long side 768), 1 = the frame as it is.
BENCHMARK_CAPTURE(BM_Detect, mobilenet_v3_fpn_960x540_model_size_300,
                  BackboneType::kMobileNetV3Large075, 300, 0.0)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(5);
BENCHMARK_CAPTURE(BM_Detect, mobilenet_v3_fpn_960x540_model_size_1000,
                  BackboneType::kMobileNetV3Large075, 1000, 0.0)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(5);
BENCHMARK_CAPTURE(BM_Detect, mobilenet_v3_fpn_960x540_full_size_300,
                  BackboneType::kMobileNetV3Large075, 300, 1.0)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(5);
BENCHMARK_CAPTURE(BM_Detect, mobilenet_v3_fpn_960x540_full_size_1000,
                  BackboneType::kMobileNetV3Large075, 1000, 1.0)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(5);
BENCHMARK_CAPTURE(BM_Detect, mobilenet_v3_fpn_960x540_model_size_300_masks,
                  BackboneType::kMobileNetV3Large075, 300, 0.0, true)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(5);
BENCHMARK_CAPTURE(BM_Detect, mobilenet_v3_fpn_960x540_full_size_1000_masks,
                  BackboneType::kMobileNetV3Large075, 1000, 1.0, true)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(5);
BENCHMARK_CAPTURE(BM_Detect, resnet18_960x540, BackboneType::kResNet18, 0)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);
BENCHMARK_CAPTURE(BM_Detect, resnet18_960x540_30proposals, BackboneType::kResNet18, 30)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);
BENCHMARK_CAPTURE(BM_Detect, vgg16_960x540, BackboneType::kVgg16, 0)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(2);
BENCHMARK(BM_Ratio)->Unit(benchmark::kMillisecond)->Iterations(1);

// The per-call cost in a run: a fresh detector (SKYSWEEP_DETECT_MODEL, masks on, the run's
// defaults) on the frames of SKYSWEEP_DETECT_FRAMES (a folder of images, e.g. a synthetic flight's
// images/, every other one as `run --key-every 2` takes them), warmed up for their size
// (Detector::WarmUp, as `run` does while the first frames decode; SKYSWEEP_DETECT_NO_WARM_UP=1:
// not), then the same frames again. The second pass is the steady state of each frame; the first
// pass's calls are printed against it.
void BM_SequenceCalls(benchmark::State& state) {
  const char* dir = std::getenv("SKYSWEEP_DETECT_FRAMES");
  const char* model = std::getenv("SKYSWEEP_DETECT_MODEL");
  if (dir == nullptr || model == nullptr) {
    state.SkipWithError(
        "set SKYSWEEP_DETECT_FRAMES (a folder of frames) and SKYSWEEP_DETECT_MODEL");
    return;
  }
  std::vector<std::string> paths;
  for (const auto& e : std::filesystem::directory_iterator(dir)) paths.push_back(e.path().string());
  std::sort(paths.begin(), paths.end());
  std::vector<ImageU8> frames;
  for (std::size_t i = 0; i < paths.size() && frames.size() < 12; i += 2)
    frames.push_back(ReadImageRgb(paths[i]));
  DetectOptions o;
  o.num_threads = 2;
  std::vector<double> first, again;
  for (auto _ : state) {
    Timer load;
    const std::unique_ptr<Detector> d = Detector::Load(model);
    state.counters["load_ms"] = load.ElapsedMs();
    if (std::getenv("SKYSWEEP_DETECT_NO_WARM_UP") == nullptr) {
      Timer warm;
      d->WarmUp(frames[0].width(), frames[0].height(), o);
      state.counters["warm_up_ms"] = warm.ElapsedMs();
    }
    for (const ImageU8& f : frames) first.push_back(1e3 * RunOnce(*d, f, o));
    for (const ImageU8& f : frames) again.push_back(1e3 * RunOnce(*d, f, o));
  }
  std::printf("call  first pass ms  steady ms  ratio\n");
  for (std::size_t i = 0; i < first.size(); ++i)
    std::printf("%4zu  %13.1f  %9.1f  %5.2f\n", i, first[i], again[i], first[i] / again[i]);
  std::vector<double> s = again;
  std::sort(s.begin(), s.end());
  state.counters["steady_median_ms"] = s[s.size() / 2];
  state.counters["first_call_ms"] = first[0];
  double worst = 0;
  for (std::size_t i = 1; i < first.size(); ++i)
    worst = std::max(worst, first[i] / s[s.size() / 2]);
  state.counters["worst_later_call_over_steady"] = worst;
}
BENCHMARK(BM_SequenceCalls)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace
}  // namespace skysweep::detect

// The allocator policy of the program (core/allocator.h; SKYSWEEP_MALLOC=system times glibc's
// defaults).
int main(int argc, char** argv) {
  skysweep::TuneAllocator();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
