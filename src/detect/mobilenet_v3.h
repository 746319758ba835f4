// MobileNetV3-Large (Howard et al., ICCV 2019) at depth multiplier 0.75 in the TF-slim layout of
// the pretrained CenterNet backbone that skysweep imports (private to src/detect; LibTorch).
//
// Every convolution carries its batch norm folded in (weight and bias only, as in the TF.js graph)
// and is re-parametrised as W = W' * s with a frozen per-output-channel scale s (a buffer), so the
// trainable W' sits at a normal scale while the forward pass equals the folded graph. Stride-2
// convolutions pad like TensorFlow's "SAME" (more at the bottom / right). Hard-swish is
// (c x) relu6(x + 3) and hard-sigmoid c relu6(x + 3) with c = `hard_swish_scale` (the imported
// graph stores 1/6 as float16: 0.16662598). Input: RGB scaled to 0..1 (the stem weights of the
// 0..255 graph are multiplied by 255 on import).
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

namespace skysweep::detect {

// A convolution with folded batch norm: y = conv(pad(x), weight * scale[o]) + bias.
class FoldedConvImpl : public torch::nn::Module {
 public:
  FoldedConvImpl(int in, int out, int kernel, int stride, int groups);
  torch::Tensor forward(const torch::Tensor& x);
  // Sets the effective (folded) weight [O, I/g, k, k] and bias [O]: scale = per-channel RMS of
  // `weight` relative to a Kaiming-normal draw of this fan-in, weight = `weight` / scale.
  void SetFolded(const torch::Tensor& weight, const torch::Tensor& bias);
  torch::Tensor EffectiveWeight() const;
  // weight *= scale, scale = 1: the same function, and forward() skips the per-call product.
  // Idempotent; call it after the weights are loaded (loading may set scale again).
  void MultiplyScaleIntoWeight();

  torch::Tensor weight, bias, scale;

 private:
  int kernel_, stride_, groups_;
  bool unit_scale_ = false;  // scale is all ones (MultiplyScaleIntoWeight)
};
TORCH_MODULE(FoldedConv);

// One TF-slim "expanded_conv" unit: [1x1 expand] -> kxk depthwise -> [squeeze-excite] -> 1x1
// project (linear), residual when the shape is kept.
struct MobileNetBlockSpec {
  int in, expand, kernel, out, stride;
  bool squeeze_excite, hard_swish;
  int se_channels;  // squeeze width (0 without SE)
};
// The 15 units of MobileNetV3-Large x0.75 as stored in the imported graph.
const std::vector<MobileNetBlockSpec>& MobileNetV3Large075Blocks();

class MobileNetBlockImpl : public torch::nn::Module {
 public:
  MobileNetBlockImpl(const MobileNetBlockSpec& spec, float hard_swish_scale);
  torch::Tensor forward(const torch::Tensor& x);

  MobileNetBlockSpec spec;
  FoldedConv expand{nullptr}, depthwise{nullptr}, project{nullptr};
  FoldedConv se_reduce{nullptr}, se_expand{nullptr};

 private:
  float c_;
};
TORCH_MODULE(MobileNetBlock);

// Stem (3x3/2, 16, hard-swish) + 15 units + `extern1` (1x1, 480, hard-swish). Features:
// stride 8 (unit 5, 32 ch), stride 16 (unit 11, 88 ch), stride 32 (extern1, 480 ch).
class MobileNetV3Impl : public torch::nn::Module {
 public:
  explicit MobileNetV3Impl(float hard_swish_scale);
  struct Features {
    torch::Tensor stem, c3, c4, c5_units, c5;  // c5_units: unit 14 output (120 ch) before extern1
  };
  Features ForwardAll(const torch::Tensor& x);
  std::vector<torch::Tensor> forward(const torch::Tensor& x);  // {c3, c4, c5}
  static std::vector<int> Channels() { return {32, 88, 480}; }
  // Modules of the first n units (unit 0 = stem, unit k = block k - 1, unit 16 = extern1).
  std::vector<std::shared_ptr<torch::nn::Module>> FrozenModules(int n);
  // MultiplyScaleIntoWeight on every folded convolution.
  void MultiplyScalesIntoWeights();

  FoldedConv stem{nullptr}, extern1{nullptr};
  std::vector<MobileNetBlock> blocks;

 private:
  float c_;
};
TORCH_MODULE(MobileNetV3);

torch::Tensor HardSwish(const torch::Tensor& x, float c);
// Pads for a TensorFlow "SAME" convolution of this kernel and stride (asymmetric for stride 2).
torch::Tensor PadSame(const torch::Tensor& x, int kernel, int stride);

}  // namespace skysweep::detect
