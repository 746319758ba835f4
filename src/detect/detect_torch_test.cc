// Tests of the LibTorch detector: RoI pooling against a direct computation, tensor box coding
// against the reference, model-file round trip, torchvision checkpoint import.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "detector_impl.h"
#include "faster_rcnn.h"
#include "roi_ops.h"
#include "skysweep/core/error.h"
#include "skysweep/detect/box_coding.h"
#include "skysweep/detect/detector.h"
#include "skysweep/detect/training.h"
#include "skysweep/io/image_io.h"

namespace skysweep::detect {
namespace {
namespace fs = std::filesystem;

torch::Tensor TestBoxes() {
  return torch::tensor({0.f,   0.f,  160.f, 160.f, 17.f,  33.f,  95.f,  70.f,  100.f, 5.f,
                        108.f, 12.f, 3.f,   40.f,  250.f, 155.f, 150.f, 150.f, 400.f, 400.f})
      .view({5, 4});
}

TEST(RoiOpsTest, MaxPoolMatchesDirectComputation) {
  torch::manual_seed(3);
  const torch::Tensor f = torch::randn({1, 5, 11, 13});
  const torch::Tensor b = TestBoxes();
  const torch::Tensor fast = RoiMaxPool(f, b, 16, 7);
  const torch::Tensor ref = RoiMaxPoolReference(f, b, 16, 7);
  ASSERT_EQ(fast.sizes(), (std::vector<int64_t>{5, 5, 7, 7}));
  EXPECT_TRUE(torch::equal(fast, ref));
  // Hand check: box 0 covers cells [0, 10) x [0, 10); bin (0, 0) spans [0, 2) x [0, 2).
  const float m = f.index({0, 2, torch::indexing::Slice(0, 2), torch::indexing::Slice(0, 2)})
                      .max()
                      .item<float>();
  EXPECT_FLOAT_EQ(fast[0][2][0][0].item<float>(), m);
  // Gradient flows to the arg-max cell only.
  torch::Tensor g = f.clone().requires_grad_(true);
  RoiMaxPool(g, b.index({torch::indexing::Slice(2, 3)}), 16, 2).sum().backward();
  EXPECT_GT(g.grad().abs().sum().item<float>(), 0);
}

TEST(RoiOpsTest, AlignOfLinearFieldIsExact) {
  // Bilinear sampling of f(x, y) = x + 2 y (feature-cell centres at i + 0.5) reproduces the
  // field at the bin centres exactly; bin centre of bin k: x0 + (k + 0.5) * w / P.
  const int h = 12, w = 15;
  torch::Tensor f = torch::empty({1, 1, h, w});
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) f[0][0][y][x] = (x + 0.5f) + 2 * (y + 0.5f);
  const torch::Tensor b =
      torch::tensor({32.f, 48.f, 96.f, 144.f}).view({1, 4});  // cells [2, 6) x [3, 9)
  const torch::Tensor out = RoiAlign(f, b, 16, 4, 2);
  for (int py = 0; py < 4; ++py)
    for (int px = 0; px < 4; ++px) {
      const float cx = 2 + (px + 0.5f) * 1.0f, cy = 3 + (py + 0.5f) * 1.5f;
      EXPECT_NEAR(out[0][0][py][px].item<float>(), cx + 2 * cy, 1e-4);
    }
}

// Boxes inside an 11 x 13 stride-16 map, of every size class the pyramid uses, one thinner than
// a cell and one on the map's far edge.
torch::Tensor InsideBoxes() {
  return torch::tensor({0.f,   0.f,   160.f, 160.f, 17.f, 33.f, 95.f,  70.f,
                        100.f, 5.f,   108.f, 12.f,  3.f,  40.f, 200.f, 150.f,
                        150.f, 150.f, 208.f, 176.f, 60.f, 20.f, 61.5f, 90.f})
      .view({6, 4});
}

TEST(RoiOpsTest, AlignMatchesGridSampleReferenceForwardAndBackward) {
  torch::manual_seed(5);
  for (const int sampling : {1, 2, 3}) {
    const torch::Tensor f = torch::randn({1, 19, 11, 13});
    const torch::Tensor b = TestBoxes();  // includes boxes past the map (border clamping)
    torch::Tensor fa = f.clone().requires_grad_(true), fr = f.clone().requires_grad_(true);
    const torch::Tensor fast = RoiAlign(fa, b, 16, 7, sampling);
    const torch::Tensor ref = RoiAlignReference(fr, b, 16, 7, sampling);
    ASSERT_EQ(fast.sizes(), ref.sizes());
    EXPECT_TRUE(torch::allclose(fast, ref, 1e-5, 1e-5)) << "sampling " << sampling;
    const torch::Tensor g = torch::randn(fast.sizes());
    (fast * g).sum().backward();
    (ref * g).sum().backward();
    EXPECT_TRUE(torch::allclose(fa.grad(), fr.grad(), 1e-4, 1e-4)) << "sampling " << sampling;
  }
}

TEST(RoiOpsTest, AlignGradientMatchesFiniteDifferences) {
  torch::manual_seed(6);
  const torch::Tensor f = torch::randn({1, 3, 6, 7}, torch::kDouble).to(torch::kFloat);
  const torch::Tensor b = torch::tensor({5.f, 9.f, 70.f, 60.f}).view({1, 4});
  torch::Tensor x = f.clone().requires_grad_(true);
  RoiAlign(x, b, 16, 3, 2).pow(2).sum().backward();
  const float eps = 0.1f;  // the loss is quadratic in f: central differences are exact
  for (const int64_t i : {0, 17, 40, 85, 100}) {
    torch::Tensor p = f.clone(), m = f.clone();
    p.view(-1)[i] += eps;
    m.view(-1)[i] -= eps;
    const double numeric = (RoiAlign(p, b, 16, 3, 2).pow(2).sum().item<double>() -
                            RoiAlign(m, b, 16, 3, 2).pow(2).sum().item<double>()) /
                           (2 * eps);
    EXPECT_NEAR(x.grad().view(-1)[i].item<double>(), numeric, 2e-3) << i;
  }
}

TEST(RoiOpsTest, AlignIsIndependentOfTheThreadCount) {
  torch::manual_seed(7);
  const torch::Tensor f = torch::randn({1, 64, 11, 13});
  const int before = at::get_num_threads();
  at::set_num_threads(1);
  torch::Tensor a1 = f.clone().requires_grad_(true);
  const torch::Tensor o1 = RoiAlign(a1, InsideBoxes(), 16, 7, 2);
  o1.sum().backward();
  at::set_num_threads(2);
  torch::Tensor a2 = f.clone().requires_grad_(true);
  const torch::Tensor o2 = RoiAlign(a2, InsideBoxes(), 16, 7, 2);
  o2.sum().backward();
  at::set_num_threads(before);
  EXPECT_TRUE(torch::equal(o1, o2));
  EXPECT_TRUE(torch::equal(a1.grad(), a2.grad()));
}

// torchvision.ops.roi_align(aligned=True) as the oracle: src/detect/roi_align_oracle.py writes
// its inputs, outputs and input gradient (torch.save); SKYSWEEP_ROI_ALIGN_ORACLE names the file.
TEST(RoiOpsTest, AlignMatchesTorchvision) {
  const char* path = std::getenv("SKYSWEEP_ROI_ALIGN_ORACLE");
  if (path == nullptr || !fs::exists(path))
    GTEST_SKIP() << "no torchvision oracle file (SKYSWEEP_ROI_ALIGN_ORACLE)";
  std::ifstream in(path, std::ios::binary);
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)),
                                std::istreambuf_iterator<char>());
  const c10::Dict<c10::IValue, c10::IValue> d = torch::pickle_load(bytes).toGenericDict();
  auto get = [&](const char* key) { return d.at(key).toTensor(); };
  const torch::Tensor features = get("features"), boxes = get("boxes");
  const int stride = static_cast<int>(get("stride").item<int64_t>());
  const int pool = static_cast<int>(get("pool").item<int64_t>());
  const int sampling = static_cast<int>(get("sampling").item<int64_t>());
  torch::Tensor x = features.clone().requires_grad_(true);
  const torch::Tensor out = RoiAlign(x, boxes, stride, pool, sampling);
  EXPECT_TRUE(torch::allclose(out, get("output"), 1e-5, 2e-5))
      << (out - get("output")).abs().max().item<float>();
  (out * get("grad_output")).sum().backward();
  EXPECT_TRUE(torch::allclose(x.grad(), get("grad_features"), 1e-4, 1e-4))
      << (x.grad() - get("grad_features")).abs().max().item<float>();
}

TEST(BoxTensorsTest, MatchReference) {
  const std::vector<Box> anchors = GenerateAnchors(AnchorOptions{}, 3, 2);
  const torch::Tensor a =
      torch::from_blob(const_cast<Box*>(anchors.data()), {30, 4}, torch::kFloat).clone();
  torch::manual_seed(1);
  const torch::Tensor d = torch::randn({30, 4}) * 0.5;
  const std::array<float, 4> wt = {10, 10, 5, 5};
  const torch::Tensor dec = DecodeBoxes(d, a, wt);
  const torch::Tensor enc = EncodeBoxes(dec, a, wt);
  for (int i = 0; i < 30; ++i) {
    const Delta di = {d[i][0].item<float>(), d[i][1].item<float>(), d[i][2].item<float>(),
                      d[i][3].item<float>()};
    const Box r = DecodeBox(di, anchors[i], wt);
    for (int k = 0; k < 4; ++k) {
      EXPECT_NEAR(dec[i][k].item<float>(), r[k], 1e-3);
      EXPECT_NEAR(enc[i][k].item<float>(), di[k], 1e-4);
    }
  }
  const torch::Tensor iou = BoxIouMatrix(a.index({torch::indexing::Slice(0, 3)}),
                                         a.index({torch::indexing::Slice(0, 2)}));
  EXPECT_NEAR(iou[1][1].item<float>(), 1.0f, 1e-6);
  EXPECT_NEAR(iou[0][1].item<float>(), BoxIoU(anchors[0], anchors[1]), 1e-6);
}

class TempDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("skysweep_detect_torch_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(TempDirTest, ModelFileRoundTripAndDetect) {
  DetectorConfig c;
  c.rpn_post_nms_test = 20;
  auto det = Detector::Create(c, 5);
  const std::string path = (dir_ / "m.skym").string();
  det->Save(path, /*float16=*/false);
  auto back = Detector::Load(path);
  EXPECT_EQ(back->config().ToJson(), c.ToJson());
  auto p0 = det->impl()->net->named_parameters();
  for (const auto& p : back->impl()->net->named_parameters())
    ASSERT_TRUE(torch::equal(p.value(), p0[p.key()])) << p.key();
  // float16 storage: values within half precision.
  det->Save(path, true);
  back = Detector::Load(path);
  for (const auto& p : back->impl()->net->named_parameters())
    ASSERT_TRUE(torch::allclose(p.value(), p0[p.key()], 1e-3, 1e-4)) << p.key();
  ImageU8 image(200, 150, 3);
  for (int y = 0; y < 150; ++y)
    for (int x = 0; x < 200; ++x) image(x, y, 0) = static_cast<std::uint8_t>((x * 7 + y * 3) & 255);
  DetectOptions o;
  o.score_threshold = 0.0f;
  o.num_threads = 1;
  const auto rois = back->Detect(image.view(), o);
  for (const Roi& r : rois) {
    EXPECT_GE(r.x0, 0);
    EXPECT_LE(r.x1, 200);
    EXPECT_LE(r.y1, 150);
  }
  o.tile_width = o.tile_height = 128;
  o.tile_overlap = 32;
  EXPECT_NO_THROW(back->Detect(image.view(), o));
  std::ofstream(dir_ / "bad.skym") << "not a model";
  EXPECT_THROW(Detector::Load((dir_ / "bad.skym").string()), InputError);
  EXPECT_THROW(Detector::Load((dir_ / "missing.skym").string()), InputError);
}

TEST(DetectorConfigTest, JsonRoundTripAndValidation) {
  DetectorConfig c;
  c.backbone = BackboneType::kVgg16;
  c.roi_pool = RoiPoolType::kAlign;
  c.anchors.scales = {1, 2};
  const DetectorConfig d = DetectorConfig::FromJson(c.ToJson(), "test");
  EXPECT_EQ(d.ToJson(), c.ToJson());
  EXPECT_THROW(DetectorConfig::FromJson(R"({"backbone": "resnet50"})", "t"), InputError);
  EXPECT_THROW(DetectorConfig::FromJson(R"({"pool_sise": 7})", "t"), InputError);
}

TEST_F(TempDirTest, TorchvisionCheckpointLandsInTheRightLayers) {
  if (std::system("/usr/bin/python3 -c 'import torch' > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "python3-torch absent";
  const std::string ckpt = (dir_ / "resnet18-test.pth").string();
  const std::string script = (dir_ / "make.py").string();
  std::ofstream(script) << "import torch\n"
                           "sd = {}\n"
                           "sd['conv1.weight'] = torch.full((64, 3, 7, 7), 0.5)\n"
                           "sd['bn1.running_var'] = torch.arange(64, dtype=torch.float32)\n"
                           "sd['layer3.1.conv2.weight'] = torch.full((256, 256, 3, 3), -0.25)\n"
                           "sd['layer2.0.downsample.1.weight'] = torch.full((128,), 3.0)\n"
                           "sd['layer4.0.conv1.weight'] = torch.full((512, 256, 3, 3), 0.125)\n"
                           "sd['fc.weight'] = torch.zeros(1000, 512)\n"
                           "torch.save(sd, '"
                        << ckpt << "')\n";
  ASSERT_EQ(std::system(("/usr/bin/python3 " + script).c_str()), 0);
  auto det = Detector::Create(DetectorConfig{}, 1);
  EXPECT_EQ(LoadTorchvisionCheckpoint(det.get(), ckpt), 5);
  auto p = det->impl()->net->named_parameters();
  auto b = det->impl()->net->named_buffers();
  EXPECT_TRUE(torch::all(p["backbone.conv1.weight"] == 0.5).item<bool>());
  EXPECT_TRUE(torch::equal(b["backbone.bn1.running_var"], torch::arange(64, torch::kFloat)));
  EXPECT_TRUE(torch::all(p["backbone.layer3.1.conv2.weight"] == -0.25).item<bool>());
  EXPECT_TRUE(torch::all(p["backbone.layer2.0.downsample.1.weight"] == 3.0).item<bool>());
  EXPECT_TRUE(torch::all(p["roi_head.layer4.0.conv1.weight"] == 0.125).item<bool>());
  EXPECT_FALSE(torch::all(p["backbone.layer3.1.conv1.weight"] == -0.25).item<bool>());
  // A VGG model finds nothing in a ResNet checkpoint.
  DetectorConfig vc;
  vc.backbone = BackboneType::kVgg16;
  vc.vgg_fc_dim = 64;
  auto vgg = Detector::Create(vc, 1);
  EXPECT_THROW(LoadTorchvisionCheckpoint(vgg.get(), ckpt), InputError);
  // torchvision VGG-16 names: features.<i> convs, classifier.0 / .3 (shape-mismatched fc6 skipped).
  const std::string vckpt = (dir_ / "vgg16-test.pth").string();
  std::ofstream(script) << "import torch\n"
                           "sd = {}\n"
                           "sd['features.0.weight'] = torch.full((64, 3, 3, 3), 0.75)\n"
                           "sd['features.28.bias'] = torch.arange(512, dtype=torch.float32)\n"
                           "sd['classifier.0.weight'] = torch.zeros(4096, 25088)\n"
                           "torch.save(sd, '"
                        << vckpt << "')\n";
  ASSERT_EQ(std::system(("/usr/bin/python3 " + script).c_str()), 0);
  EXPECT_EQ(LoadTorchvisionCheckpoint(vgg.get(), vckpt), 2);
  auto vp = vgg->impl()->net->named_parameters();
  EXPECT_TRUE(torch::all(vp["backbone.features.0.weight"] == 0.75).item<bool>());
  EXPECT_TRUE(torch::equal(vp["backbone.features.28.bias"], torch::arange(512, torch::kFloat)));
  // The paper's configuration: conv blocks 1-2 frozen (features 0..9), block 3 on trains.
  EXPECT_FALSE(vp["backbone.features.0.weight"].requires_grad());
  EXPECT_FALSE(vp["backbone.features.7.weight"].requires_grad());
  EXPECT_TRUE(vp["backbone.features.10.weight"].requires_grad());
}

// `init_model` starts a run from a model file's weights (fine-tuning / continuing a shipped model):
// with a vanishing learning rate the trained model keeps the initial weights, not the seed's; a
// model of another architecture is refused by name; `pretrained` and `init_model` are exclusive.
TEST_F(TempDirTest, TrainingStartsFromInitModel) {
  DetectorConfig c;
  c.anchors.scales = {2, 4};
  c.rpn_pre_nms_train = 200;
  c.rpn_post_nms_train = 20;
  c.rpn_batch = 32;
  c.roi_batch = 8;
  const std::string init = (dir_ / "init.skym").string();
  Detector::Create(c, /*seed=*/7)->Save(init, /*float16=*/false);

  ImageU8 im(64, 64, 3);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x)
      for (int ch = 0; ch < 3; ++ch)
        im(x, y, ch) = static_cast<std::uint8_t>((x > 16 && x < 48 && y > 20) ? 200 : 60);
  DetectionSample s;
  s.image_path = (dir_ / "img.png").string();
  s.width = s.height = 64;
  s.boxes = {Roi{17, 21, 48, 64}};
  s.ignore = {false};
  WriteImage(s.image_path, im.view());
  std::ofstream((dir_ / "ann.json").string()) << SamplesToCocoJson({s});

  TrainOptions o;
  o.model = c;
  DatasetSpec d;
  d.name = "one";
  d.annotations = (dir_ / "ann.json").string();
  o.datasets = {d};
  o.output_model = (dir_ / "out.skym").string();
  o.init_model = init;
  o.iterations = 1;
  o.base_lr = 1e-30;
  o.momentum = 0;
  o.weight_decay = 0;
  o.warmup_iterations = 0;
  o.lr_steps = {};
  o.seed = 1;
  o.log_every = 1;
  EXPECT_EQ(TrainOptions::FromJson(o.ToJson(), "t").init_model, init);
  EXPECT_EQ(RunTrain(o).iterations_done, 1);
  auto initial = Detector::Load(init)->impl()->net->named_parameters();
  auto trained = Detector::Load(o.output_model)->impl()->net->named_parameters();
  auto seeded = Detector::Create(c, 1)->impl()->net->named_parameters();
  for (const char* name : {"backbone.conv1.weight", "backbone.layer3.1.conv2.weight",
                           "roi_head.layer4.0.conv1.weight"}) {
    // float16 storage of the output: equal to the initial weights within its rounding.
    EXPECT_TRUE(torch::allclose(trained[name], initial[name], 1e-3, 1e-4)) << name;
    EXPECT_FALSE(torch::allclose(seeded[name], initial[name], 1e-3, 1e-4)) << name;
  }

  TrainOptions other = o;
  other.model.anchors.scales = {1, 2, 4};  // RPN head of another shape
  other.work_dir = (dir_ / "other").string();
  try {
    RunTrain(other);
    ADD_FAILURE() << "a model of another architecture was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("init.skym"), std::string::npos) << e.what();
  }
  TrainOptions both = o;
  both.pretrained = "resnet18-f37072fd.pth";
  EXPECT_EQ(both.Validate().field, "init_model");
  EXPECT_NE(both.Validate().detail.find("excludes pretrained"), std::string::npos);
  TrainOptions missing = o;
  missing.init_model = (dir_ / "none.skym").string();
  missing.work_dir = (dir_ / "missing").string();
  EXPECT_THROW(RunTrain(missing), InputError);
}

}  // namespace
}  // namespace skysweep::detect

namespace skysweep::detect {
namespace {

DetectorConfig MobileNetTestConfig() {
  DetectorConfig c;
  c.backbone = BackboneType::kMobileNetV3Large075;
  c.anchors.stride = 8;
  c.anchors.scales = {2, 4};
  c.roi_pool = RoiPoolType::kAlign;
  c.fpn_channels = 32;
  c.box_head_dim = 64;
  c.rpn_post_nms_test = 30;
  c.input_long_side = 160;
  c.mean = {0, 0, 0};
  c.std = {1, 1, 1};
  return c;
}

TEST(MobileNetV3Test, TensorflowSamePaddingIsAsymmetric) {
  // 3x3 stride 2 on an even side pads 0 before, 1 after; on an odd side 1 and 1; 5x5: 1 / 2.
  const torch::Tensor even = PadSame(torch::ones({1, 1, 6, 8}), 3, 2);
  EXPECT_EQ(even.sizes(), (std::vector<int64_t>{1, 1, 7, 9}));
  EXPECT_EQ(even[0][0][0][0].item<float>(), 1.0f);  // nothing added at the top / left
  EXPECT_EQ(even[0][0][6][8].item<float>(), 0.0f);
  const torch::Tensor odd = PadSame(torch::ones({1, 1, 7, 7}), 3, 2);
  EXPECT_EQ(odd.sizes(), (std::vector<int64_t>{1, 1, 9, 9}));
  EXPECT_EQ(odd[0][0][0][0].item<float>(), 0.0f);
  EXPECT_EQ(PadSame(torch::ones({1, 1, 8, 8}), 5, 2).sizes(), (std::vector<int64_t>{1, 1, 11, 11}));
}

TEST(MobileNetV3Test, FoldedConvReparametrisationKeepsTheFunction) {
  FoldedConv conv(4, 6, 3, 2, 1);
  const torch::Tensor w =
      torch::randn({6, 4, 3, 3}) * torch::linspace(0.01, 50, 6).view({6, 1, 1, 1});
  const torch::Tensor b = torch::randn({6});
  conv->SetFolded(w, b);
  EXPECT_TRUE(torch::allclose(conv->EffectiveWeight(), w, 1e-5, 1e-6));
  // The trainable part has the Kaiming scale of its fan-in whatever the folded magnitude.
  const torch::Tensor rms = conv->weight.pow(2).mean({1, 2, 3}).sqrt();
  EXPECT_TRUE(torch::allclose(rms, torch::full({6}, std::sqrt(2.0 / 36)), 1e-4, 1e-5));
  const torch::Tensor x = torch::randn({1, 4, 9, 10});
  const torch::Tensor ref = torch::conv2d(PadSame(x, 3, 2), w, b, 2);
  EXPECT_TRUE(torch::allclose(conv->forward(x), ref, 1e-4, 1e-4));
}

TEST(MobileNetV3Test, PyramidStridesAndChannels) {
  torch::manual_seed(3);
  FasterRcnn net(MobileNetTestConfig());
  net->eval();
  torch::NoGradGuard no_grad;
  const FeatureMaps f = net->Features(torch::rand({1, 3, 123, 201}));
  ASSERT_EQ(f.maps.size(), 4u);
  EXPECT_EQ(f.strides, (std::vector<int>{8, 16, 32, 64}));
  // TF "SAME": each stride-2 step gives ceil(n / 2).
  const int64_t h[] = {16, 8, 4, 2}, w[] = {26, 13, 7, 4};
  for (int l = 0; l < 4; ++l) {
    EXPECT_EQ(f.maps[l].size(1), 32);
    EXPECT_EQ(f.maps[l].size(2), h[l]) << l;
    EXPECT_EQ(f.maps[l].size(3), w[l]) << l;
  }
}

TEST(MobileNetV3Test, EachRoiIsPooledFromTheLevelOfItsSize) {
  torch::manual_seed(4);
  FasterRcnn net(MobileNetTestConfig());
  torch::NoGradGuard no_grad;
  const FeatureMaps f = net->Features(torch::rand({1, 3, 512, 512}));
  // sqrt(area) 40 -> P3 (stride 8), 150 -> P4, 300 -> P5.
  const torch::Tensor rois =
      torch::tensor({10.f, 10.f, 50.f, 50.f, 100.f, 100.f, 250.f, 250.f, 0.f, 0.f, 300.f, 300.f})
          .view({3, 4});
  const torch::Tensor pooled = net->Pool(f, rois);
  ASSERT_EQ(pooled.size(0), 3);
  for (int i = 0; i < 3; ++i) {
    const torch::Tensor direct = RoiAlign(f.maps[i], rois.slice(0, i, i + 1), f.strides[i], 7, 2);
    EXPECT_TRUE(torch::allclose(pooled.slice(0, i, i + 1), direct)) << "roi " << i;
  }
}

TEST_F(TempDirTest, MobileNetModelRoundTripUsesItsInputSize) {
  auto det = Detector::Create(MobileNetTestConfig(), 5);
  const std::string path = (dir_ / "m.skym").string();
  det->Save(path, /*float16=*/false);
  auto back = Detector::Load(path);
  EXPECT_EQ(back->config().ToJson(), det->config().ToJson());
  DetectOptions o;
  o.score_threshold = 0.0f;
  o.num_threads = 1;
  // The model records its input size: a 640x480 frame goes in at 160x120.
  EXPECT_DOUBLE_EQ(back->InputScale(640, 480, o), 0.25);
  o.scale = 0.5;
  EXPECT_DOUBLE_EQ(back->InputScale(640, 480, o), 0.5);
  o.scale = 0;
  ImageU8 image(640, 480, 3);
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x) image(x, y, 1) = static_cast<std::uint8_t>((x * 5 + y * 3) & 255);
  for (const Roi& r : back->Detect(image.view(), o)) {
    EXPECT_GE(r.x0, 0);
    EXPECT_LE(r.x1, 640);
    EXPECT_LE(r.y1, 480);
  }
  // Weights of the wrong shape are refused naming the tensor.
  DetectorConfig other = MobileNetTestConfig();
  other.fpn_channels = 48;
  Detector::Create(other, 1)->Save((dir_ / "other.skym").string(), false);
  auto net = FasterRcnn(MobileNetTestConfig());
  torch::serialize::InputArchive archive;
  OpenModelArchive((dir_ / "other.skym").string(), &archive);
  try {
    LoadNetWeights(*net, archive, "other.skym");
    ADD_FAILURE() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("other.skym: tensor fpn."), std::string::npos) << e.what();
  }
}

// Determinism: the same model, image and thread count give the same boxes, bit for bit, from one
// detector called twice and from a second detector loaded from the same file.
TEST_F(TempDirTest, DetectionsAreIdenticalForTheSameThreadCount) {
  const std::string path = (dir_ / "m.skym").string();
  Detector::Create(MobileNetTestConfig(), 11)->Save(path, /*float16=*/false);
  const auto a = Detector::Load(path);
  const auto b = Detector::Load(path);
  ImageU8 image(320, 240, 3);
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 320; ++x)
      for (int c = 0; c < 3; ++c)
        image(x, y, c) = static_cast<std::uint8_t>((x * (3 + c) ^ y * 5) & 255);
  const auto same = [](const std::vector<Roi>& p, const std::vector<Roi>& q) {
    if (p.size() != q.size()) return false;
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (p[i].x0 != q[i].x0 || p[i].y0 != q[i].y0 || p[i].x1 != q[i].x1 || p[i].y1 != q[i].y1 ||
          p[i].score != q[i].score)
        return false;
    }
    return true;
  };
  for (int threads : {1, 2}) {
    DetectOptions o;
    o.score_threshold = 0.0f;
    o.num_threads = threads;
    const auto first = a->Detect(image.view(), o);
    ASSERT_FALSE(first.empty());
    EXPECT_TRUE(same(first, a->Detect(image.view(), o))) << threads << " thread(s), same detector";
    EXPECT_TRUE(same(first, b->Detect(image.view(), o)))
        << threads << " thread(s), second detector";
  }
}

TEST(MaskHeadTest, TargetsAreTheOutlineOnTheBoxGrid) {
  // Box [10, 30) x [20, 40) on a 4 x 4 grid (cells of 5 px); the outline covers its left half.
  const std::vector<Polygon> outline = {{{10, 20}, {20, 20}, {20, 40}, {10, 40}}};
  const torch::Tensor t =
      MaskTargets({&outline}, torch::tensor({10.f, 20.f, 30.f, 40.f}).view({1, 4}), 4);
  ASSERT_EQ(t.sizes(), (std::vector<int64_t>{1, 4, 4}));
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 4; ++x) EXPECT_EQ(t[0][y][x].item<float>(), x < 2 ? 1.f : 0.f) << x << y;
}

// The mask head runs at fixed batch sizes (MaskBatchBucket): a box's probabilities do not depend
// on how many boxes share its batch, nor on the zero rows that fill it.
TEST(MaskHeadTest, PaddedBatchesGiveEachBoxItsOwnProbabilities) {
  EXPECT_EQ(MaskBatchBucket(1), 8);
  EXPECT_EQ(MaskBatchBucket(8), 8);
  EXPECT_EQ(MaskBatchBucket(9), 16);
  EXPECT_EQ(MaskBatchBucket(100), 128);
  DetectorConfig config = MobileNetTestConfig();
  config.mask_head = true;
  config.mask_pool_size = 7;
  FasterRcnn net(config);
  net->eval();
  torch::NoGradGuard no_grad;
  ImageU8 image(160, 120, 3);
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 160; ++x)
      for (int c = 0; c < 3; ++c) image(x, y, c) = static_cast<std::uint8_t>((7 * x + 3 * y) & 255);
  const FeatureMaps f = net->Features(ImageToTensor(image.view(), config));
  std::vector<float> coords;
  for (int i = 0; i < 9; ++i) {
    const float x0 = 5.0f * i, y0 = 3.0f * i;
    coords.insert(coords.end(), {x0, y0, x0 + 30 + 10 * i, y0 + 25 + 8 * i});
  }
  const torch::Tensor nine = torch::from_blob(coords.data(), {9, 4}, torch::kFloat).clone();
  const torch::Tensor all = net->MaskProbabilities(f, nine);                    // padded to 16
  const torch::Tensor three = net->MaskProbabilities(f, nine.narrow(0, 0, 3));  // to 8
  ASSERT_EQ(all.sizes(), (std::vector<int64_t>{9, 14, 14}));
  ASSERT_EQ(three.sizes(), (std::vector<int64_t>{3, 14, 14}));
  EXPECT_TRUE(torch::allclose(all.narrow(0, 0, 3), three, 1e-5, 1e-6));
  EXPECT_GT((all[0] - all[8]).abs().max().item<float>(), 0.0f);  // boxes do differ
}

// A detector warmed up for a size detects exactly as before.
TEST(DetectorTest, WarmUpChangesNoResult) {
  DetectorConfig config = MobileNetTestConfig();
  config.mask_head = true;
  config.mask_pool_size = 7;
  const auto detector = Detector::Create(config, 5);
  ImageU8 image(200, 150, 3);
  for (int y = 0; y < 150; ++y)
    for (int x = 0; x < 200; ++x)
      for (int c = 0; c < 3; ++c)
        image(x, y, c) = static_cast<std::uint8_t>(((x / 25 + y / 20) % 3) * 80 + c * 10);
  DetectOptions o;
  o.score_threshold = 0.0f;
  o.max_detections = 20;
  const std::vector<Roi> before = detector->Detect(image.view(), o);
  detector->WarmUp(200, 150, o);
  const std::vector<Roi> after = detector->Detect(image.view(), o);
  ASSERT_EQ(before.size(), after.size());
  for (std::size_t i = 0; i < before.size(); ++i) {
    EXPECT_EQ(before[i].x0, after[i].x0);
    EXPECT_EQ(before[i].score, after[i].score);
    EXPECT_EQ(before[i].outline, after[i].outline);
  }
  EXPECT_THROW(detector->WarmUp(0, 150, o), InputError);
}

TEST_F(TempDirTest, MaskHeadTrainsAloneAndGivesOutlinesInsideTheBoxes) {
  DetectorConfig config = MobileNetTestConfig();
  config.mask_head = true;
  config.mask_pool_size = 7;
  const std::string plain = (dir_ / "plain.skym").string();
  Detector::Create(MobileNetTestConfig(), 3)->Save(plain, false);
  // A model without a mask head starts one that has it: its weights load, the branch keeps its
  // initialisation.
  FasterRcnn net(config);
  {
    torch::serialize::InputArchive archive;
    OpenModelArchive(plain, &archive);
    EXPECT_THROW(LoadNetWeights(*net, archive, plain), InputError);
    LoadNetWeights(*net, archive, plain, "mask_head.");
  }
  net->FreezeAllButMaskHead();
  net->SetTraining(true);
  const std::vector<torch::Tensor> trainable = net->TrainableParameters();
  ASSERT_FALSE(trainable.empty());
  std::size_t mask_params = 0;
  for (const auto& p : net->named_parameters())
    if (p.key().rfind("mask_head.", 0) == 0) ++mask_params;
  EXPECT_EQ(trainable.size(), mask_params);
  // One training step on a bright square "building": a finite mask loss whose gradient reaches
  // the mask branch only.
  ImageU8 image(160, 120, 3);
  image.Fill(40);
  for (int y = 30; y < 80; ++y)
    for (int x = 50; x < 110; ++x)
      for (int c = 0; c < 3; ++c) image(x, y, c) = 220;
  const torch::Tensor x = ImageToTensor(image.view(), config);
  const torch::Tensor gt = torch::tensor({50.f, 30.f, 110.f, 80.f}).view({1, 4});
  const torch::Tensor ignore = torch::zeros({1}, torch::kBool);
  const std::vector<std::vector<Polygon>> outlines = {{{{50, 30}, {110, 30}, {110, 80}, {50, 80}}}};
  std::mt19937 rng(1);
  const DetectionLosses losses = net->ForwardTrain(x, gt, ignore, &rng, outlines);
  ASSERT_TRUE(losses.mask.defined());
  EXPECT_GT(losses.mask.item<double>(), 0);
  EXPECT_TRUE(std::isfinite(losses.Total().item<double>()));
  losses.Total().backward();
  for (const auto& p : net->named_parameters()) {
    const bool in_mask_head = p.key().rfind("mask_head.", 0) == 0;
    EXPECT_EQ(p.value().grad().defined(), in_mask_head) << p.key();
  }
  // Without outlines the loss is 0 and has no gradient.
  std::mt19937 rng2(1);
  EXPECT_EQ(net->ForwardTrain(x, gt, ignore, &rng2).mask.item<double>(), 0);

  // Save / load keeps the mask head; detections and given boxes get outlines inside their boxes.
  net->eval();
  const std::string path = (dir_ / "mask.skym").string();
  SaveNet(*net, config, path, false);
  const auto det = Detector::Load(path);
  EXPECT_TRUE(det->has_masks());
  EXPECT_FALSE(Detector::Load(plain)->has_masks());
  DetectOptions o;
  o.score_threshold = 0.0f;
  o.num_threads = 1;
  o.mask_threshold = 0.01f;  // random-ish weights: take almost every cell
  const std::vector<Roi> given = {Roi(50, 30, 110, 80), Roi(0, 0, 20, 20)};
  const std::vector<Roi> with = det->Outlines(image.view(), given, o);
  ASSERT_EQ(with.size(), 2u);
  for (const Roi& r : with) {
    for (const Polygon& p : r.outline) {
      for (const auto& v : p) {
        EXPECT_GE(v[0], r.x0);
        EXPECT_LE(v[0], r.x1);
        EXPECT_GE(v[1], r.y0);
        EXPECT_LE(v[1], r.y1);
      }
    }
  }
  for (const Roi& r : det->Detect(image.view(), o)) EXPECT_GE(r.x1, r.x0);
  o.masks = false;
  for (const Roi& r : det->Detect(image.view(), o)) EXPECT_TRUE(r.outline.empty());
  EXPECT_THROW(Detector::Load(plain)->Outlines(image.view(), given, o), InputError);
}

}  // namespace
}  // namespace skysweep::detect
