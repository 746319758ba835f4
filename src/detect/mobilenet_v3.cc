// MobileNetV3-Large x0.75 with folded batch norms (see mobilenet_v3.h). The block table equals the
// graph of the imported TF.js model (TF-slim naming: expanded_conv, expanded_conv_1 .. _14); the
// importer (tfjs_import.cc) checks every weight shape against it.
#include "mobilenet_v3.h"

#include <cmath>

#include "skysweep/core/error.h"

namespace skysweep::detect {
namespace F = torch::nn::functional;

torch::Tensor HardSwish(const torch::Tensor& x, float c) {
  // Inference: one fused kernel (x relu6(x + 3) / 6) and one in-place scale, no temporaries.
  if (!torch::GradMode::is_enabled()) return torch::hardswish(x).mul_(6.0f * c);
  return (x * c) * torch::clamp(x + 3.0f, 0.0f, 6.0f);
}

torch::Tensor PadSame(const torch::Tensor& x, int kernel, int stride) {
  auto total = [&](int64_t in) {
    const int64_t out = (in + stride - 1) / stride;
    return std::max<int64_t>((out - 1) * stride + kernel - in, 0);
  };
  const int64_t th = total(x.size(2)), tw = total(x.size(3));
  if (th == 0 && tw == 0) return x;
  return torch::constant_pad_nd(x, {tw / 2, tw - tw / 2, th / 2, th - th / 2}, 0.0);
}

FoldedConvImpl::FoldedConvImpl(int in, int out, int kernel, int stride, int groups)
    : kernel_(kernel), stride_(stride), groups_(groups) {
  weight = register_parameter("weight", torch::empty({out, in / groups, kernel, kernel}));
  bias = register_parameter("bias", torch::zeros({out}));
  scale = register_buffer("scale", torch::ones({out}));
  torch::nn::init::kaiming_normal_(weight, 0.0, torch::kFanIn, torch::kReLU);
}

torch::Tensor FoldedConvImpl::EffectiveWeight() const {
  return unit_scale_ ? weight : weight * scale.view({-1, 1, 1, 1});
}

void FoldedConvImpl::MultiplyScaleIntoWeight() {
  torch::NoGradGuard no_grad;
  weight.mul_(scale.view({-1, 1, 1, 1}));
  scale.fill_(1.0f);
  unit_scale_ = true;
}

torch::Tensor FoldedConvImpl::forward(const torch::Tensor& x) {
  // Stride 1 with an odd kernel pads symmetrically, as conv2d's own padding does.
  if (stride_ == 1) {
    return F::conv2d(x, EffectiveWeight(),
                     F::Conv2dFuncOptions().bias(bias).padding(kernel_ / 2).groups(groups_));
  }
  return F::conv2d(PadSame(x, kernel_, stride_), EffectiveWeight(),
                   F::Conv2dFuncOptions().bias(bias).stride(stride_).groups(groups_));
}

void FoldedConvImpl::SetFolded(const torch::Tensor& w, const torch::Tensor& b) {
  torch::NoGradGuard no_grad;
  SKYSWEEP_CHECK(w.sizes() == weight.sizes() && b.sizes() == bias.sizes());
  const double fan_in = static_cast<double>(w.size(1) * w.size(2) * w.size(3));
  const torch::Tensor rms = w.to(torch::kFloat).pow(2).mean({1, 2, 3}).sqrt();
  torch::Tensor s = rms / std::sqrt(2.0 / fan_in);
  s = torch::where(s > 0, s, torch::ones_like(s));
  scale.copy_(s);
  unit_scale_ = false;
  weight.copy_(w.to(torch::kFloat) / s.view({-1, 1, 1, 1}));
  bias.copy_(b.to(torch::kFloat));
}

const std::vector<MobileNetBlockSpec>& MobileNetV3Large075Blocks() {
  // in, expand (0 = none), kernel, out, stride, SE, hard-swish, SE width
  static const std::vector<MobileNetBlockSpec> kBlocks = {
      {16, 0, 3, 16, 1, false, false, 0},     {16, 64, 3, 24, 2, false, false, 0},
      {24, 72, 3, 24, 1, false, false, 0},    {24, 72, 5, 32, 2, true, false, 24},
      {32, 96, 5, 32, 1, true, false, 24},    {32, 96, 5, 32, 1, true, false, 24},
      {32, 192, 3, 64, 2, false, true, 0},    {64, 160, 3, 64, 1, false, true, 0},
      {64, 144, 3, 64, 1, false, true, 0},    {64, 144, 3, 64, 1, false, true, 0},
      {64, 384, 3, 88, 1, true, true, 96},    {88, 528, 3, 88, 1, true, true, 136},
      {88, 528, 5, 120, 2, true, true, 136},  {120, 720, 5, 120, 1, true, true, 184},
      {120, 720, 5, 120, 1, true, true, 184},
  };
  return kBlocks;
}

MobileNetBlockImpl::MobileNetBlockImpl(const MobileNetBlockSpec& s, float c) : spec(s), c_(c) {
  const int mid = s.expand > 0 ? s.expand : s.in;
  if (s.expand > 0) expand = register_module("expand", FoldedConv(s.in, s.expand, 1, 1, 1));
  depthwise = register_module("depthwise", FoldedConv(mid, mid, s.kernel, s.stride, mid));
  if (s.squeeze_excite) {
    se_reduce = register_module("se_reduce", FoldedConv(mid, s.se_channels, 1, 1, 1));
    se_expand = register_module("se_expand", FoldedConv(s.se_channels, mid, 1, 1, 1));
  }
  project = register_module("project", FoldedConv(mid, s.out, 1, 1, 1));
}

torch::Tensor MobileNetBlockImpl::forward(const torch::Tensor& x) {
  auto act = [&](const torch::Tensor& t) {
    return spec.hard_swish ? HardSwish(t, c_) : torch::relu(t);
  };
  torch::Tensor y = expand ? act(expand(x)) : x;
  y = act(depthwise(y));
  if (se_reduce) {
    const torch::Tensor g = se_expand(torch::relu(se_reduce(y.mean({2, 3}, /*keepdim=*/true))));
    y = (torch::clamp(g + 3.0f, 0.0f, 6.0f) * c_) * y;
  }
  y = project(y);
  return spec.stride == 1 && spec.in == spec.out ? y + x : y;
}

MobileNetV3Impl::MobileNetV3Impl(float c) : c_(c) {
  stem = register_module("stem", FoldedConv(3, 16, 3, 2, 1));
  for (std::size_t i = 0; i < MobileNetV3Large075Blocks().size(); ++i) {
    blocks.push_back(register_module("block" + std::to_string(i),
                                     MobileNetBlock(MobileNetV3Large075Blocks()[i], c)));
  }
  extern1 = register_module("extern1", FoldedConv(120, 480, 1, 1, 1));
}

MobileNetV3Impl::Features MobileNetV3Impl::ForwardAll(const torch::Tensor& x) {
  Features f;
  f.stem = HardSwish(stem(x), c_);
  torch::Tensor y = f.stem;
  for (std::size_t i = 0; i < blocks.size(); ++i) {
    y = blocks[i]->forward(y);
    if (i == 5) f.c3 = y;
    if (i == 11) f.c4 = y;
  }
  f.c5_units = y;
  f.c5 = HardSwish(extern1(y), c_);
  return f;
}

std::vector<torch::Tensor> MobileNetV3Impl::forward(const torch::Tensor& x) {
  Features f = ForwardAll(x);
  return {f.c3, f.c4, f.c5};
}

std::vector<std::shared_ptr<torch::nn::Module>> MobileNetV3Impl::FrozenModules(int n) {
  std::vector<std::shared_ptr<torch::nn::Module>> out;
  if (n >= 1) out.push_back(stem.ptr());
  for (int k = 0; k + 1 < n && k < static_cast<int>(blocks.size()); ++k)
    out.push_back(blocks[k].ptr());
  if (n >= 17) out.push_back(extern1.ptr());
  return out;
}

void MobileNetV3Impl::MultiplyScalesIntoWeights() {
  for (auto& m : modules(/*include_self=*/false))
    if (auto* conv = m->as<FoldedConvImpl>()) conv->MultiplyScaleIntoWeight();
}

}  // namespace skysweep::detect
