// Short overfit runs: a handful of synthetic images with rectangular "buildings" -> train the
// ResNet-18 detector from scratch, and the MobileNetV3-FPN detector from the pretrained backbone,
// through RunTrain and evaluate through RunEvalDetect on the same images; a working detector
// reaches AP50 > 0.9 (a broken loss, sampler, pyramid or decoder does not).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>

#include "skysweep/detect/training.h"
#include "skysweep/io/image_io.h"

namespace skysweep::detect {
namespace {
namespace fs = std::filesystem;

// Four 160x160 images with three roofs each; writes them and dir/ann.json.
std::vector<DetectionSample> MakeOverfitData(const fs::path& dir) {
  std::mt19937 rng(7);
  std::vector<DetectionSample> samples;
  const int kSize = 160;
  for (int i = 0; i < 4; ++i) {
    ImageU8 im(kSize, kSize, 3);
    std::uniform_int_distribution<int> noise(60, 110);
    for (int y = 0; y < kSize; ++y)
      for (int x = 0; x < kSize; ++x) {
        const int g = noise(rng);
        im(x, y, 0) = static_cast<std::uint8_t>(g);
        im(x, y, 1) = static_cast<std::uint8_t>(g + 30);
        im(x, y, 2) = static_cast<std::uint8_t>(g - 20);
      }
    DetectionSample s;
    s.image_path = (dir / ("img" + std::to_string(i) + ".png")).string();
    s.width = s.height = kSize;
    // Non-overlapping roofs on a 2 x 2 grid of 80 px cells.
    std::vector<int> cells = {0, 1, 2, 3};
    std::shuffle(cells.begin(), cells.end(), rng);
    for (int k = 0; k < 3; ++k) {
      const int cx = (cells[k] % 2) * 80, cy = (cells[k] / 2) * 80;
      const int w = std::uniform_int_distribution<int>(32, 64)(rng),
                h = std::uniform_int_distribution<int>(32, 64)(rng);
      const int x0 = cx + std::uniform_int_distribution<int>(4, 76 - w)(rng);
      const int y0 = cy + std::uniform_int_distribution<int>(4, 76 - h)(rng);
      const int shade = std::uniform_int_distribution<int>(170, 240)(rng);
      for (int y = y0; y < y0 + h; ++y)
        for (int x = x0; x < x0 + w; ++x) {
          const bool edge = x < x0 + 3 || y < y0 + 3 || x >= x0 + w - 3 || y >= y0 + h - 3;
          for (int c = 0; c < 3; ++c)
            im(x, y, c) = static_cast<std::uint8_t>(edge ? 30 : shade - 25 * c);
        }
      s.boxes.push_back(Roi{double(x0), double(y0), double(x0 + w), double(y0 + h)});
      s.ignore.push_back(false);
    }
    WriteImage(s.image_path, im.view());
    samples.push_back(s);
  }
  std::ofstream((dir / "ann.json").string()) << SamplesToCocoJson(samples);
  return samples;
}

// Trains `o` (datasets and schedule filled in here) on the images and returns AP50 on them.
double TrainAndEvaluate(TrainOptions o, const std::vector<DetectionSample>& samples,
                        const fs::path& dir) {
  DatasetSpec d;
  d.name = "overfit";
  d.annotations = (dir / "ann.json").string();
  o.datasets = {d};
  o.output_model = (dir / "overfit.skym").string();
  o.warmup_iterations = 20;
  o.lr_steps = {o.iterations * 4 / 5};
  o.num_threads = 1;
  o.log_every = 20;
  o.checkpoint_every = 1000;
  const TrainResult r = RunTrain(o);
  EXPECT_EQ(r.iterations_done, o.iterations);
  EvalDetectOptions e;
  e.model = o.output_model;
  e.samples = samples;
  e.out_dir = (dir / "eval").string();
  const DetectionEvalResult m = RunEvalDetect(e);
  EXPECT_TRUE(fs::exists(dir / "eval" / "pr_curve.png"));
  EXPECT_TRUE(fs::exists(dir / "eval" / "metrics.json"));
  std::cout << "AP50 " << m.ap50 << ", COCO AP " << m.coco_ap << "\n";
  return m.ap50;
}

fs::path TestDir(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("skysweep_detect_overfit_" + name + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir;
}

TEST(DetectOverfitTest, HandfulOfSyntheticImagesReachesAp50) {
  const fs::path dir = TestDir("resnet");
  const std::vector<DetectionSample> samples = MakeOverfitData(dir);
  TrainOptions o;
  o.model.frozen_blocks = 0;
  o.model.anchors.scales = {2, 4};
  o.model.rpn_pre_nms_train = 2000;
  o.model.rpn_post_nms_train = 100;
  o.model.rpn_batch = 64;
  o.model.roi_batch = 16;
  o.base_lr = 0.02;
  o.iterations = 150;
  EXPECT_GT(TrainAndEvaluate(o, samples, dir), 0.9);
  fs::remove_all(dir);
}

TEST(DetectOverfitTest, MobileNetFpnFromPretrainedBackboneReachesAp50) {
  const std::string model_json =
      SKYSWEEP_SOURCE_DIR "/.cache/pretrained/mobilenetv3_centernet/model.json";
  if (!fs::exists(model_json))
    GTEST_SKIP() << model_json << " absent (scripts/fetch-pretrained.sh fetches it)";
  const fs::path dir = TestDir("mobilenet");
  const std::vector<DetectionSample> samples = MakeOverfitData(dir);
  TrainOptions o;
  o.model.backbone = BackboneType::kMobileNetV3Large075;
  o.model.anchors.stride = 8;
  o.model.anchors.scales = {2, 4, 8};
  o.model.roi_pool = RoiPoolType::kAlign;
  o.model.fpn_channels = 64;
  o.model.box_head_dim = 128;
  o.model.frozen_blocks = 17;  // the shipped recipe: pyramid and heads on the frozen backbone
  o.model.mean = {0, 0, 0};
  o.model.std = {1, 1, 1};
  o.model.rpn_pre_nms_train = 1000;
  o.model.rpn_post_nms_train = 100;
  o.model.rpn_batch = 64;
  o.model.roi_batch = 16;
  o.pretrained = (dir / "backbone.pt").string();
  ImportTfjsBackbone(model_json, o.pretrained);
  o.base_lr = 0.01;
  o.iterations = 300;
  EXPECT_GT(TrainAndEvaluate(o, samples, dir), 0.9);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace skysweep::detect
