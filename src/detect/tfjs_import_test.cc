// The imported MobileNetV3 backbone against the original TF.js graph (the oracle): the outputs of
// the stem and of strides 8, 16 and 32 for the oracle's fixed input must agree to <= 1e-4
// relative (max |diff| / max |value|). The oracle outputs come from scripts/tfjs-oracle.sh (ctest
// runs it first); the test skips with one line when the weights or the outputs are absent.
#include "tfjs_import.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "mobilenet_v3.h"
#include "skysweep/core/error.h"
#include "skysweep/detect/detector.h"
#include "skysweep/detect/tfjs_weights.h"

namespace skysweep::detect {
namespace {
namespace fs = std::filesystem;

std::string EnvOr(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? v : fallback;
}

torch::Tensor ReadNhwc(const fs::path& path, const std::vector<int64_t>& shape) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in.good()) << path;
  int64_t n = 1;
  for (int64_t s : shape) n *= s;
  torch::Tensor t = torch::empty(shape, torch::kFloat);
  in.read(reinterpret_cast<char*>(t.data_ptr<float>()), n * 4);
  EXPECT_EQ(in.gcount(), n * 4) << path;
  return t.permute({0, 3, 1, 2}).contiguous();  // NHWC -> NCHW
}

double RelativeError(const torch::Tensor& ours, const torch::Tensor& oracle) {
  return (ours - oracle).abs().max().item<double>() /
         std::max(1e-12, oracle.abs().max().item<double>());
}

void CompareWithOracle(const std::string& oracle_dir) {
  const std::string model_json = EnvOr("SKYSWEEP_PRETRAINED_MODEL", SKYSWEEP_PRETRAINED_MODEL_JSON);
  if (!fs::exists(model_json))
    GTEST_SKIP() << model_json << " absent (scripts/fetch-pretrained.sh fetches it)";
  const fs::path dir(oracle_dir);
  if (!fs::exists(dir / "outputs.json"))
    GTEST_SKIP() << (dir / "outputs.json") << " absent (scripts/tfjs-oracle.sh)";
  std::ifstream meta_in(dir / "outputs.json");
  const nlohmann::json meta = nlohmann::json::parse(meta_in);

  const TfjsWeights weights = ReadTfjsWeights(model_json);
  const DetectorConfig config;
  MobileNetV3 net(config.hard_swish_scale);
  ImportTfjsBackboneInto(*net, weights, config.hard_swish_scale);
  net->eval();

  const std::vector<int64_t> input_shape = meta.at("input").at("shape").get<std::vector<int64_t>>();
  const torch::Tensor x =
      ReadNhwc(dir / "input.f32", input_shape) / 255.0f;  // the graph takes 0..255
  torch::NoGradGuard no_grad;
  const MobileNetV3Impl::Features f = net->ForwardAll(x);
  const std::map<std::string, torch::Tensor> ours = {
      {"stem", f.stem}, {"c3", f.c3}, {"c4", f.c4}, {"c5", f.c5_units}, {"extern1", f.c5}};
  int compared = 0;
  for (const auto& o : meta.at("outputs")) {
    const std::string name = o.at("name").get<std::string>();
    const auto it = ours.find(name);
    ASSERT_NE(it, ours.end()) << "oracle output " << name << " has no counterpart";
    const torch::Tensor oracle =
        ReadNhwc(dir / (name + ".f32"), o.at("shape").get<std::vector<int64_t>>());
    ASSERT_EQ(it->second.sizes(), oracle.sizes()) << name;
    const double err = RelativeError(it->second, oracle);
    std::cout << "  " << name << " " << oracle.sizes() << ": relative error " << err << "\n";
    EXPECT_LE(err, 1e-4) << name;
    ++compared;
  }
  EXPECT_EQ(compared, 5);
}

TEST(TfjsImportTest, BackboneMatchesTfjsGraph512) { CompareWithOracle(SKYSWEEP_ORACLE_DIR "/512"); }
// Odd sizes exercise TensorFlow's asymmetric "SAME" padding of the stride-2 convolutions.
TEST(TfjsImportTest, BackboneMatchesTfjsGraphOddSize) {
  CompareWithOracle(SKYSWEEP_ORACLE_DIR "/300x400");
}

TEST(TfjsImportTest, BackboneFileRoundTripAndErrors) {
  const std::string model_json = EnvOr("SKYSWEEP_PRETRAINED_MODEL", SKYSWEEP_PRETRAINED_MODEL_JSON);
  if (!fs::exists(model_json))
    GTEST_SKIP() << model_json << " absent (scripts/fetch-pretrained.sh fetches it)";
  const fs::path tmp = fs::temp_directory_path() / ("skysweep_tfjs_" + std::to_string(::getpid()));
  fs::create_directories(tmp);
  const std::string out = (tmp / "backbone.pt").string();
  EXPECT_GT(ImportTfjsBackbone(model_json, out), 100);
  const DetectorConfig config;
  MobileNetV3 a(config.hard_swish_scale), b(config.hard_swish_scale);
  ImportTfjsBackboneInto(*a, ReadTfjsWeights(model_json), config.hard_swish_scale);
  LoadBackboneFile(*b, out, config.hard_swish_scale);
  const torch::Tensor x = torch::rand({1, 3, 64, 96});
  torch::NoGradGuard no_grad;
  EXPECT_TRUE(torch::equal(a->forward(x)[2], b->forward(x)[2]));
  // Another hard-swish constant is refused with one line naming the file.
  try {
    LoadBackboneFile(*b, out, 1.0f / 6.0f);
    ADD_FAILURE() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("hard_swish_scale"), std::string::npos) << e.what();
  }
  // A missing output folder leaves nothing behind.
  EXPECT_THROW(ImportTfjsBackbone((tmp / "missing.json").string(), (tmp / "x.pt").string()),
               InputError);
  EXPECT_FALSE(fs::exists(tmp / "x.pt"));
  fs::remove_all(tmp);
}

}  // namespace
}  // namespace skysweep::detect
