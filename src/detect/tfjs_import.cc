// TF.js graph model -> skysweep MobileNetV3 backbone file, and loading that file into a network.
// The TF-slim names of the pretrained CenterNet graph map one to one onto mobilenet_v3.h's
// modules; the folded batch norms arrive as `<conv>_weights` + `<conv>_bn_offset`, the
// squeeze-excite convolutions as `weights` + `biases`. The graph takes RGB 0..255, ours 0..1: the
// stem weights are multiplied by 255.
#include "tfjs_import.h"

#include <torch/torch.h>

#include <cmath>
#include <fstream>
#include <string>

#include "detector_impl.h"
#include "mobilenet_v3.h"
#include "skysweep/core/error.h"
#include "skysweep/core/logging.h"
#include "skysweep/detect/detector.h"
#include "skysweep/detect/tfjs_weights.h"
#include "skysweep/io/image_io.h"

namespace skysweep::detect {
namespace {

constexpr const char* kBackboneKey = "skysweep_backbone";

// A TF.js tensor as a torch tensor in its manifest shape, checked against `expected` (TF layout).
torch::Tensor TfTensor(const TfjsWeights& w, const std::string& name,
                       const std::vector<int64_t>& expected) {
  const TfjsTensor& t = w.Get(name);
  SKYSWEEP_REQUIRE(t.shape == expected)
      << w.model_path << ": weight '" << name << "' has shape " << torch::IntArrayRef(t.shape)
      << ", the backbone needs " << torch::IntArrayRef(expected);
  return torch::from_blob(const_cast<float*>(t.values.data()), t.shape, torch::kFloat).clone();
}

// Folded conv from HWIO (`depthwise` = false) or HWC1 (true) weights plus a bias vector.
void SetConv(FoldedConvImpl& conv, const TfjsWeights& w, const std::string& weight_name,
             const std::string& bias_name, bool depthwise, float weight_factor = 1.0f) {
  const auto s = conv.weight.sizes();  // [O, I/g, k, k]
  const int64_t o = s[0], i = s[1], k = s[2];
  torch::Tensor weight;
  if (depthwise) {
    weight = TfTensor(w, weight_name, {k, k, o, 1}).permute({2, 3, 0, 1});  // -> [C, 1, k, k]
  } else {
    weight = TfTensor(w, weight_name, {k, k, i, o}).permute({3, 2, 0, 1});  // -> [O, I, k, k]
  }
  conv.SetFolded(weight.contiguous() * weight_factor, TfTensor(w, bias_name, {o}));
}

void CheckConstant(const TfjsWeights& w, const std::string& name, float expected) {
  const TfjsTensor* t = w.Find(name);
  if (t == nullptr) return;  // the graph may share constants; absent ones are not checked
  SKYSWEEP_REQUIRE(t->values.size() == 1 &&
                   std::abs(t->values[0] - expected) <= 1e-6f * std::abs(expected))
      << w.model_path << ": constant '" << name << "' is "
      << (t->values.empty() ? NAN : t->values[0]) << ", the backbone uses " << expected;
}

std::string BlockPrefix(std::size_t i) {
  return i == 0 ? "MobilenetV3/expanded_conv/"
                : "MobilenetV3/expanded_conv_" + std::to_string(i) + "/";
}

}  // namespace

int ImportTfjsBackboneInto(MobileNetV3Impl& net, const TfjsWeights& w, float hard_swish_scale) {
  torch::NoGradGuard no_grad;
  const std::string t0 = "tower_0/";
  SetConv(*net.stem, w, t0 + "MobilenetV3/Conv/Conv2D_weights",
          t0 + "MobilenetV3/Conv/Conv2D_bn_offset", false, 255.0f);
  CheckConstant(w, t0 + "MobilenetV3/Conv/hard_swish/mul_1/y", hard_swish_scale);
  CheckConstant(w, t0 + "MobilenetV3/Conv/hard_swish/add/y", 3.0f);
  int convs = 1;
  for (std::size_t i = 0; i < net.blocks.size(); ++i) {
    MobileNetBlockImpl& b = *net.blocks[i];
    const std::string p = t0 + BlockPrefix(i);
    if (b.expand) {
      SetConv(*b.expand, w, p + "expand/Conv2D_weights", p + "expand/Conv2D_bn_offset", false);
      ++convs;
    }
    SetConv(*b.depthwise, w, p + "depthwise/depthwise_weights", p + "depthwise/depthwise_bn_offset",
            true);
    ++convs;
    if (b.se_reduce) {
      const std::string se =
          BlockPrefix(i) + "squeeze_excite/";  // SE weights lack the tower_0/ prefix
      SetConv(*b.se_reduce, w, se + "Conv/weights", se + "Conv/biases", false);
      SetConv(*b.se_expand, w, se + "Conv_1/weights", se + "Conv_1/biases", false);
      CheckConstant(w, p + "squeeze_excite/Conv_1/mul/y", hard_swish_scale);
      CheckConstant(w, p + "squeeze_excite/Conv_1/add/y", 3.0f);
      convs += 2;
    }
    SetConv(*b.project, w, p + "project/Conv2D_weights", p + "project/Conv2D_bn_offset", false);
    ++convs;
    if (b.spec.hard_swish) {
      for (const char* part : {"expand", "depthwise"}) {
        CheckConstant(w, p + part + "/hard_swish/mul_1/y", hard_swish_scale);
        CheckConstant(w, p + part + "/hard_swish/add/y", 3.0f);
      }
    }
  }
  SetConv(*net.extern1, w, t0 + "extern1/Conv2D_weights", t0 + "extern1/Conv2D_bn_offset", false);
  CheckConstant(w, t0 + "extern1/hard_swish/mul_1/y", hard_swish_scale);
  return convs + 1;
}

int ImportTfjsBackbone(const std::string& model_json_path, const std::string& out_path) {
  const TfjsWeights w = ReadTfjsWeights(model_json_path);
  const DetectorConfig defaults;
  MobileNetV3 net(defaults.hard_swish_scale);
  const int convs = ImportTfjsBackboneInto(*net, w, defaults.hard_swish_scale);
  torch::serialize::OutputArchive archive;
  archive.write(kBackboneKey,
                c10::IValue(std::string(ToString(BackboneType::kMobileNetV3Large075))));
  archive.write("hard_swish_scale", c10::IValue(static_cast<double>(defaults.hard_swish_scale)));
  archive.write("source", c10::IValue(model_json_path));
  int tensors = 0;
  for (const auto& p : net->named_parameters()) {
    archive.write("p." + p.key(), p.value().detach().clone());
    ++tensors;
  }
  for (const auto& b : net->named_buffers()) {
    archive.write("b." + b.key(), b.value().detach().clone());
    ++tensors;
  }
  WriteFileAtomically(out_path, [&](const std::string& temp) { archive.save_to(temp); });
  SKYSWEEP_LOG(kInfo) << model_json_path << ": " << convs << " convolutions -> " << out_path << " ("
                      << tensors << " tensors)";
  return tensors;
}

int LoadBackboneFile(MobileNetV3Impl& net, const std::string& path, float hard_swish_scale) {
  torch::serialize::InputArchive archive;
  OpenModelArchive(path, &archive);
  c10::IValue kind, scale;
  SKYSWEEP_REQUIRE(archive.try_read(kBackboneKey, kind) && kind.isString())
      << path << ": not a skysweep backbone file (make one with `skysweep import tfjs-backbone`)";
  SKYSWEEP_REQUIRE(kind.toStringRef() == ToString(BackboneType::kMobileNetV3Large075))
      << path << ": backbone '" << kind.toStringRef() << "', the model needs "
      << ToString(BackboneType::kMobileNetV3Large075);
  SKYSWEEP_REQUIRE(archive.try_read("hard_swish_scale", scale) &&
                   std::abs(scale.toDouble() - hard_swish_scale) <= 1e-7)
      << path << ": hard_swish_scale differs from the model config's " << hard_swish_scale;
  torch::NoGradGuard no_grad;
  int n = 0;
  for (auto& p : net.named_parameters()) {
    torch::Tensor t;
    SKYSWEEP_REQUIRE(archive.try_read("p." + p.key(), t)) << path << ": missing tensor " << p.key();
    SKYSWEEP_REQUIRE(t.sizes() == p.value().sizes())
        << path << ": tensor " << p.key() << " has shape " << t.sizes() << ", expected "
        << p.value().sizes();
    p.value().copy_(t.to(torch::kFloat));
    ++n;
  }
  for (auto& b : net.named_buffers()) {
    torch::Tensor t;
    SKYSWEEP_REQUIRE(archive.try_read("b." + b.key(), t)) << path << ": missing buffer " << b.key();
    SKYSWEEP_REQUIRE(t.sizes() == b.value().sizes())
        << path << ": buffer " << b.key() << " has shape " << t.sizes() << ", expected "
        << b.value().sizes();
    b.value().copy_(t.to(b.value().scalar_type()));
    ++n;
  }
  return n;
}

}  // namespace skysweep::detect
