// Faster R-CNN (Ren et al., NIPS 2015) with the backbones of Ruf et al. 2018: ResNet-18 C4 + res5
// RoI head (He et al. 2016 / Detectron "C4" design) and VGG-16 conv5_3 + fc6/fc7. Approximate
// joint training: RPN and head losses summed, no gradient through the proposal coordinates.
// Deviations: the RPN objectness is one sigmoid logit per anchor (equivalent to the paper's
// 2-way softmax); all anchors take part in training (torchvision), not only those inside the image.
#include "faster_rcnn.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "roi_ops.h"
#include "skysweep/core/error.h"
#include "skysweep/io/roi_mask.h"

namespace skysweep::detect {
namespace nn = torch::nn;
using torch::indexing::Slice;

// ---- box tensors ------------------------------------------------------------------------------
torch::Tensor EncodeBoxes(const torch::Tensor& boxes, const torch::Tensor& anchors,
                          const std::array<float, 4>& wt) {
  const auto aw = anchors.select(1, 2) - anchors.select(1, 0),
             ah = anchors.select(1, 3) - anchors.select(1, 1);
  const auto acx = anchors.select(1, 0) + 0.5 * aw, acy = anchors.select(1, 1) + 0.5 * ah;
  const auto bw = boxes.select(1, 2) - boxes.select(1, 0),
             bh = boxes.select(1, 3) - boxes.select(1, 1);
  const auto bcx = boxes.select(1, 0) + 0.5 * bw, bcy = boxes.select(1, 1) + 0.5 * bh;
  return torch::stack({wt[0] * (bcx - acx) / aw, wt[1] * (bcy - acy) / ah,
                       wt[2] * torch::log(bw / aw), wt[3] * torch::log(bh / ah)},
                      1);
}

torch::Tensor DecodeBoxes(const torch::Tensor& d, const torch::Tensor& anchors,
                          const std::array<float, 4>& wt) {
  static const double kClamp = std::log(1000.0 / 16.0);
  const auto aw = anchors.select(1, 2) - anchors.select(1, 0),
             ah = anchors.select(1, 3) - anchors.select(1, 1);
  const auto acx = anchors.select(1, 0) + 0.5 * aw, acy = anchors.select(1, 1) + 0.5 * ah;
  const auto cx = acx + d.select(1, 0) / wt[0] * aw, cy = acy + d.select(1, 1) / wt[1] * ah;
  const auto w = aw * torch::exp((d.select(1, 2) / wt[2]).clamp_max(kClamp));
  const auto h = ah * torch::exp((d.select(1, 3) / wt[3]).clamp_max(kClamp));
  return torch::stack({cx - 0.5 * w, cy - 0.5 * h, cx + 0.5 * w, cy + 0.5 * h}, 1);
}

torch::Tensor BoxIouMatrix(const torch::Tensor& a, const torch::Tensor& b) {
  if (a.size(0) == 0 || b.size(0) == 0) return torch::zeros({a.size(0), b.size(0)}, a.options());
  const auto area_a = (a.select(1, 2) - a.select(1, 0)).clamp_min(0) *
                      (a.select(1, 3) - a.select(1, 1)).clamp_min(0);
  const auto area_b = (b.select(1, 2) - b.select(1, 0)).clamp_min(0) *
                      (b.select(1, 3) - b.select(1, 1)).clamp_min(0);
  const auto lt = torch::max(a.index({Slice(), torch::indexing::None, Slice(0, 2)}),
                             b.index({torch::indexing::None, Slice(), Slice(0, 2)}));
  const auto rb = torch::min(a.index({Slice(), torch::indexing::None, Slice(2, 4)}),
                             b.index({torch::indexing::None, Slice(), Slice(2, 4)}));
  const auto wh = (rb - lt).clamp_min(0);
  const auto inter = wh.select(2, 0) * wh.select(2, 1);
  return inter / (area_a.unsqueeze(1) + area_b.unsqueeze(0) - inter).clamp_min(1e-9);
}

torch::Tensor ImageToTensor(ImageView<const std::uint8_t> image, const DetectorConfig& config) {
  SKYSWEEP_REQUIRE(!image.empty() && (image.channels == 3 || image.channels == 1))
      << "detector input must be a non-empty RGB or gray image (got " << image.width << "x"
      << image.height << "x" << image.channels << ")";
  torch::Tensor t = torch::empty({3, image.height, image.width});
  auto a = t.accessor<float, 3>();
  for (int c = 0; c < 3; ++c) {
    const float scale = 1.0f / (255.0f * config.std[c]), offset = config.mean[c] / config.std[c];
    const int src_c = image.channels == 3 ? c : 0;
    for (int y = 0; y < image.height; ++y) {
      const std::uint8_t* row = image.Row(y);
      for (int x = 0; x < image.width; ++x)
        a[c][y][x] = row[x * image.channels + src_c] * scale - offset;
    }
  }
  return t.unsqueeze(0);
}

// ---- backbone -----------------------------------------------------------------------------------
namespace {

nn::Conv2d Conv(int in, int out, int k, int stride, int pad, bool bias) {
  return nn::Conv2d(nn::Conv2dOptions(in, out, k).stride(stride).padding(pad).bias(bias));
}

// torchvision BasicBlock: conv1, bn1, conv2, bn2, downsample.{0,1}.
class BasicBlockImpl : public nn::Module {
 public:
  BasicBlockImpl(int in, int out, int stride) {
    conv1 = register_module("conv1", Conv(in, out, 3, stride, 1, false));
    bn1 = register_module("bn1", nn::BatchNorm2d(out));
    conv2 = register_module("conv2", Conv(out, out, 3, 1, 1, false));
    bn2 = register_module("bn2", nn::BatchNorm2d(out));
    if (stride != 1 || in != out) {
      downsample = register_module(
          "downsample", nn::Sequential(Conv(in, out, 1, stride, 0, false), nn::BatchNorm2d(out)));
    }
  }
  torch::Tensor forward(torch::Tensor x) {
    torch::Tensor y = torch::relu(bn1(conv1(x)));
    y = bn2(conv2(y));
    return torch::relu(y + (downsample ? downsample->forward(x) : x));
  }
  nn::Conv2d conv1{nullptr}, conv2{nullptr};
  nn::BatchNorm2d bn1{nullptr}, bn2{nullptr};
  nn::Sequential downsample{nullptr};
};
TORCH_MODULE(BasicBlock);

nn::Sequential ResLayer(int in, int out, int stride) {
  return nn::Sequential(BasicBlock(in, out, stride), BasicBlock(out, out, 1));
}

// VGG-16 "features" up to relu5_3 (indices as torchvision: convs at
// 0,2,5,7,10,12,14,17,19,21,24,26,28).
nn::Sequential VggFeatures() {
  nn::Sequential s;
  const int cfg[] = {64, 64, -1, 128, 128, -1, 256, 256, 256, -1, 512, 512, 512, -1, 512, 512, 512};
  int in = 3;
  for (int c : cfg) {
    if (c < 0) {
      s->push_back(nn::MaxPool2d(nn::MaxPool2dOptions(2).stride(2)));
    } else {
      s->push_back(Conv(in, c, 3, 1, 1, true));
      s->push_back(nn::ReLU(nn::ReLUOptions(true)));
      in = c;
    }
  }
  return s;  // 30 modules (0..29); pool5 (30) is dropped: stride 16
}

void InitResNet(nn::Module& m) {
  for (auto& sub : m.modules(false)) {
    if (auto* c = sub->as<nn::Conv2d>()) {
      nn::init::kaiming_normal_(c->weight, 0.0, torch::kFanOut, torch::kReLU);
    } else if (auto* b = sub->as<nn::BatchNorm2d>()) {
      nn::init::ones_(b->weight);
      nn::init::zeros_(b->bias);
    }
  }
}

}  // namespace

BackboneImpl::BackboneImpl(const DetectorConfig& config) : type_(config.backbone) {
  if (type_ == BackboneType::kResNet18) {
    conv1_ = register_module("conv1", Conv(3, 64, 7, 2, 3, false));
    bn1_ = register_module("bn1", nn::BatchNorm2d(64));
    layer1_ = register_module("layer1", ResLayer(64, 64, 1));
    layer2_ = register_module("layer2", ResLayer(64, 128, 2));
    layer3_ = register_module("layer3", ResLayer(128, 256, 2));
    channels_ = 256;
    InitResNet(*this);
  } else {
    features_ = register_module("features", VggFeatures());
    channels_ = 512;
  }
}

torch::Tensor BackboneImpl::forward(torch::Tensor x) {
  if (type_ == BackboneType::kResNet18) {
    x = torch::relu(bn1_(conv1_(x)));
    x = torch::max_pool2d(x, 3, 2, 1);
    return layer3_->forward(layer2_->forward(layer1_->forward(x)));
  }
  return features_->forward(x);
}

std::vector<std::shared_ptr<nn::Module>> BackboneImpl::FrozenModules(int n) {
  std::vector<std::shared_ptr<nn::Module>> out;
  if (type_ == BackboneType::kResNet18) {
    if (n >= 1) {
      out.push_back(conv1_.ptr());
      out.push_back(bn1_.ptr());
    }
    const nn::Sequential layers[] = {layer1_, layer2_, layer3_};
    for (int k = 0; k + 1 < n && k < 3; ++k) out.push_back(layers[k].ptr());
  } else {
    const int block_end[] = {0, 5, 10, 17, 24};  // features index where block n+1 starts
    const int end = block_end[std::clamp(n, 0, 4)];
    for (int i = 0; i < end; ++i) out.push_back(features_[i]);
  }
  return out;
}

RoiHeadImpl::RoiHeadImpl(const DetectorConfig& config, int in_channels) : type_(config.backbone) {
  const int p = config.pool_size;
  if (type_ == BackboneType::kResNet18) {
    layer4_ = register_module("layer4", ResLayer(in_channels, 512, 2));
    dim_ = 512;
    InitResNet(*this);
  } else if (type_ == BackboneType::kVgg16) {
    const int d = config.vgg_fc_dim;
    classifier_ = register_module(
        "classifier",
        nn::Sequential(nn::Linear(in_channels * p * p, d), nn::ReLU(nn::ReLUOptions(true)),
                       nn::Dropout(0.5), nn::Linear(d, d), nn::ReLU(nn::ReLUOptions(true)),
                       nn::Dropout(0.5)));
    dim_ = d;
  } else {
    const int d = config.box_head_dim;
    classifier_ = register_module(
        "classifier",
        nn::Sequential(nn::Linear(in_channels * p * p, d), nn::ReLU(nn::ReLUOptions(true)),
                       nn::Linear(d, d), nn::ReLU(nn::ReLUOptions(true))));
    // Variance-preserving init (Detectron's "c2_xavier_fill" = Kaiming-uniform, a = 1): with
    // LibTorch's default the two layers shrink the pooled features ~36x and the head learns slowly.
    for (auto& m : classifier_->modules(false)) {
      if (auto* l = m->as<nn::Linear>()) {
        nn::init::kaiming_uniform_(l->weight, 1.0);
        nn::init::zeros_(l->bias);
      }
    }
    dim_ = d;
  }
}

torch::Tensor RoiHeadImpl::forward(torch::Tensor pooled) {
  if (type_ == BackboneType::kResNet18) return layer4_->forward(pooled).mean({2, 3});
  return classifier_->forward(pooled.flatten(1));
}

FpnImpl::FpnImpl(const std::vector<int>& in_channels, int channels) {
  input_scale =
      register_buffer("input_scale", torch::ones({static_cast<int64_t>(in_channels.size())}));
  for (std::size_t i = 0; i < in_channels.size(); ++i) {
    lateral_.push_back(register_module("lateral" + std::to_string(i),
                                       Conv(in_channels[i], channels, 1, 1, 0, true)));
    output_.push_back(
        register_module("output" + std::to_string(i), Conv(channels, channels, 3, 1, 1, true)));
  }
  for (auto& m : modules(false)) {
    if (auto* c = m->as<nn::Conv2d>()) {
      nn::init::kaiming_uniform_(c->weight, 1.0);
      nn::init::zeros_(c->bias);
    }
  }
}

std::vector<torch::Tensor> FpnImpl::forward(const std::vector<torch::Tensor>& c) {
  SKYSWEEP_CHECK(c.size() == lateral_.size());
  std::vector<torch::Tensor> p(c.size());
  const int last = static_cast<int>(c.size()) - 1;
  torch::Tensor top = lateral_.back()(c.back() * input_scale[last]);
  p.back() = output_.back()(top);
  for (int i = static_cast<int>(c.size()) - 2; i >= 0; --i) {
    const torch::Tensor lat = lateral_[i](c[i] * input_scale[i]);
    top = lat + torch::nn::functional::interpolate(
                    top, torch::nn::functional::InterpolateFuncOptions()
                             .size(std::vector<int64_t>{lat.size(2), lat.size(3)})
                             .mode(torch::kNearest));
    p[i] = output_[i](top);
  }
  p.push_back(torch::max_pool2d(p.back(), 1, 2));  // P6
  return p;
}

void FpnImpl::SetInputScales(const std::vector<std::vector<torch::Tensor>>& samples) {
  torch::NoGradGuard no_grad;
  SKYSWEEP_CHECK(!samples.empty());
  for (int64_t l = 0; l < input_scale.size(0); ++l) {
    double sum_sq = 0, n = 0;
    for (const auto& s : samples) {
      sum_sq += s[l].pow(2).sum().item<double>();
      n += static_cast<double>(s[l].numel());
    }
    const double rms = std::sqrt(sum_sq / std::max(1.0, n));
    input_scale[l] = rms > 0 ? 1.0 / rms : 1.0;
  }
}

// ---- mask branch --------------------------------------------------------------------------------
MaskHeadImpl::MaskHeadImpl(int channels) {
  for (int i = 0; i < 4; ++i) {
    convs_.push_back(
        register_module("conv" + std::to_string(i), Conv(channels, channels, 3, 1, 1, true)));
  }
  upsample_ = register_module(
      "upsample",
      nn::ConvTranspose2d(nn::ConvTranspose2dOptions(channels, channels, 2).stride(2).bias(true)));
  logits_ = register_module("logits", Conv(channels, 1, 1, 1, 0, true));
  // torchvision's initialisation: Kaiming normal (fan out, ReLU), zero biases.
  for (auto& m : modules(false)) {
    torch::Tensor* w = nullptr;
    torch::Tensor* b = nullptr;
    if (auto* c = m->as<nn::Conv2d>()) w = &c->weight, b = &c->bias;
    if (auto* t = m->as<nn::ConvTranspose2d>()) w = &t->weight, b = &t->bias;
    if (w == nullptr) continue;
    nn::init::kaiming_normal_(*w, 0.0, torch::kFanOut, torch::kReLU);
    nn::init::zeros_(*b);
  }
}

torch::Tensor MaskHeadImpl::forward(torch::Tensor x) {
  for (auto& conv : convs_) x = torch::relu(conv(x));
  return logits_(torch::relu(upsample_(x))).squeeze(1);
}

torch::Tensor MaskTargets(const std::vector<const std::vector<Polygon>*>& outlines,
                          const torch::Tensor& boxes, int size) {
  SKYSWEEP_CHECK(static_cast<int64_t>(outlines.size()) == boxes.size(0));
  torch::Tensor out = torch::zeros({boxes.size(0), size, size});
  const torch::Tensor b = boxes.to(torch::kDouble).contiguous();
  const auto a = b.accessor<double, 2>();
  ImageU8 grid(size, size, 1);
  for (int64_t r = 0; r < boxes.size(0); ++r) {
    grid.Fill(0);
    const double w = std::max(a[r][2] - a[r][0], 1e-6), h = std::max(a[r][3] - a[r][1], 1e-6);
    FillOutline(*outlines[r], MaskGrid{a[r][0], a[r][1], w / size, h / size}, 1, &grid);
    float* t = out.data_ptr<float>() + r * size * size;
    for (int y = 0; y < size; ++y)
      for (int x = 0; x < size; ++x) t[y * size + x] = grid(x, y);
  }
  return out;
}

// ---- Faster R-CNN -------------------------------------------------------------------------------
FasterRcnnImpl::FasterRcnnImpl(const DetectorConfig& config) : config_(config) {
  ThrowIfInvalid(config.Validate());
  int c = 0;
  if (config.backbone == BackboneType::kMobileNetV3Large075) {
    mobilenet_ = register_module("backbone", MobileNetV3(config.hard_swish_scale));
    fpn_ = register_module("fpn", Fpn(MobileNetV3Impl::Channels(), config.fpn_channels));
    c = config.fpn_channels;
  } else {
    backbone_ = register_module("backbone", Backbone(config));
    c = backbone_->channels();
  }
  const int a = config.anchors.NumAnchorsPerCell();
  rpn_conv_ = register_module("rpn_conv", Conv(c, c, 3, 1, 1, true));
  rpn_cls_ = register_module("rpn_cls", Conv(c, a, 1, 1, 0, true));
  rpn_box_ = register_module("rpn_box", Conv(c, 4 * a, 1, 1, 0, true));
  roi_head_ = register_module("roi_head", RoiHead(config, c));
  cls_score_ = register_module("cls_score", nn::Linear(roi_head_->dim(), 2));
  bbox_pred_ = register_module("bbox_pred", nn::Linear(roi_head_->dim(), 8));
  if (config.mask_head) mask_head_ = register_module("mask_head", MaskHead(c));
  for (auto* conv : {&rpn_conv_, &rpn_cls_, &rpn_box_}) {
    nn::init::normal_((*conv)->weight, 0.0, 0.01);
    nn::init::zeros_((*conv)->bias);
  }
  nn::init::normal_(cls_score_->weight, 0.0, 0.01);
  nn::init::zeros_(cls_score_->bias);
  nn::init::normal_(bbox_pred_->weight, 0.0, 0.001);
  nn::init::zeros_(bbox_pred_->bias);
  frozen_ = mobilenet_ ? mobilenet_->FrozenModules(config.frozen_blocks)
                       : backbone_->FrozenModules(config.frozen_blocks);
  for (auto& m : frozen_)
    for (auto& p : m->parameters()) p.set_requires_grad(false);
  for (auto& m : modules(false))
    if (m->as<nn::BatchNorm2d>()) batchnorms_.push_back(m);
  if (config.freeze_batchnorm)
    for (auto& m : batchnorms_)
      for (auto& p : m->parameters()) p.set_requires_grad(false);
}

void FasterRcnnImpl::SetTraining(bool on) {
  train(on);
  if (!on) return;
  for (auto& m : frozen_) m->eval();
  if (config_.freeze_batchnorm)
    for (auto& m : batchnorms_) m->eval();
}

void FasterRcnnImpl::FreezeAllButMaskHead() {
  SKYSWEEP_REQUIRE(has_mask_head())
      << "only the mask head is to be trained, but the model has none";
  for (auto& p : parameters()) p.set_requires_grad(false);
  for (auto& p : mask_head_->parameters()) p.set_requires_grad(true);
  // The frozen parts behave as at inference (batch statistics of the backbone are not updated).
  for (auto& m : modules(false)) m->eval();
  frozen_.clear();
  for (auto& child : children())
    if (child.get() != mask_head_.ptr().get()) frozen_.push_back(child);
}

std::vector<torch::Tensor> FasterRcnnImpl::TrainableParameters() {
  std::vector<torch::Tensor> out;
  for (auto& p : parameters())
    if (p.requires_grad()) out.push_back(p);
  return out;
}

std::pair<std::vector<torch::Tensor>, std::vector<torch::Tensor>>
FasterRcnnImpl::TrainableParameterGroups() {
  std::vector<torch::Tensor> backbone, rest;
  std::vector<const void*> in_backbone;
  torch::nn::Module* b = mobilenet_ ? static_cast<torch::nn::Module*>(mobilenet_.get())
                                    : static_cast<torch::nn::Module*>(backbone_.get());
  for (const auto& p : b->parameters()) in_backbone.push_back(p.unsafeGetTensorImpl());
  for (auto& p : parameters()) {
    if (!p.requires_grad()) continue;
    const bool is_backbone = std::find(in_backbone.begin(), in_backbone.end(),
                                       p.unsafeGetTensorImpl()) != in_backbone.end();
    (is_backbone ? backbone : rest).push_back(p);
  }
  return {backbone, rest};
}

FeatureMaps FasterRcnnImpl::Features(const torch::Tensor& image) {
  if (mobilenet_) {
    // Channels-last through backbone and pyramid: oneDNN's NHWC depthwise and 1x1 kernels are
    // faster, and RoIAlign reads the levels as [H, W, C] without a copy.
    const torch::Tensor nhwc = image.contiguous(at::MemoryFormat::ChannelsLast);
    return {fpn_->forward(mobilenet_->forward(nhwc)), {8, 16, 32, 64}};
  }
  return {{backbone_->forward(image)}, {16}};
}

torch::Tensor FasterRcnnImpl::HeadFeatures(const torch::Tensor& pooled) {
  return roi_head_->forward(pooled);
}

torch::Tensor FasterRcnnImpl::Pool(const FeatureMaps& f, const torch::Tensor& rois, int pool_size) {
  const int pool = pool_size > 0 ? pool_size : config_.pool_size;
  if (f.maps.size() == 1) {
    if (config_.roi_pool == RoiPoolType::kAlign)
      return RoiAlign(f.maps[0], rois, f.strides[0], pool, config_.align_sampling);
    return RoiMaxPool(f.maps[0], rois, f.strides[0], pool);
  }
  // Pyramid level of each RoI (FPN Eq. 1): k = floor(k0 + log2(sqrt(w h) / 224)) clamped to
  // P3..P5. k0 = 5 (P2 is absent) makes a RoI cover about 7 cells of its level: < 112 px -> P3,
  // 112-224 -> P4, larger -> P5; FPN's k0 = 4 reads each RoI one level finer. P6 feeds the RPN.
  const int levels = std::min<int>(3, static_cast<int>(f.maps.size()));
  const torch::Tensor w = (rois.select(1, 2) - rois.select(1, 0)).clamp_min(1e-3);
  const torch::Tensor h = (rois.select(1, 3) - rois.select(1, 1)).clamp_min(1e-3);
  const torch::Tensor k =
      torch::floor(config_.fpn_canonical_level + torch::log2(torch::sqrt(w * h) / 224.0 + 1e-8))
          .clamp(3, 2 + levels) -
      3;
  // Pool each level's RoIs, concatenate, and put the rows back in RoI order (one gather).
  std::vector<torch::Tensor> pooled, order;
  for (int l = 0; l < levels; ++l) {
    const torch::Tensor idx = torch::nonzero(k == l).squeeze(1);
    if (idx.numel() == 0) continue;
    pooled.push_back(
        RoiAlign(f.maps[l], rois.index({idx}), f.strides[l], pool, config_.align_sampling));
    order.push_back(idx);
  }
  if (pooled.empty()) return torch::zeros({0, f.maps[0].size(1), pool, pool}, f.maps[0].options());
  if (pooled.size() == 1) return pooled[0];
  const torch::Tensor inverse = torch::argsort(torch::cat(order));
  return torch::cat(pooled).index_select(0, inverse);
}

torch::Tensor FasterRcnnImpl::Anchors(int level, int stride, int feat_w, int feat_h) {
  if (static_cast<int>(anchor_cache_.size()) <= level) anchor_cache_.resize(level + 1);
  AnchorCache& c = anchor_cache_[level];
  if (feat_w != c.w || feat_h != c.h) {
    AnchorOptions o = config_.anchors;
    o.stride = stride;
    const std::vector<Box> a = GenerateAnchors(o, feat_w, feat_h);
    c.anchors = torch::from_blob(const_cast<Box*>(a.data()), {static_cast<int64_t>(a.size()), 4},
                                 torch::kFloat)
                    .clone();
    c.w = feat_w;
    c.h = feat_h;
  }
  return c.anchors;
}

namespace {
torch::Tensor ClipBoxes(const torch::Tensor& b, int width, int height) {
  return torch::stack({b.select(1, 0).clamp(0, width), b.select(1, 1).clamp(0, height),
                       b.select(1, 2).clamp(0, width), b.select(1, 3).clamp(0, height)},
                      1);
}

torch::Tensor Nms(const torch::Tensor& sorted_boxes, float iou, int max_keep) {
  const torch::Tensor b = sorted_boxes.contiguous();
  const std::vector<int> keep =
      HardNmsSorted(b.data_ptr<float>(), static_cast<int>(b.size(0)), iou, max_keep);
  return torch::tensor(std::vector<int64_t>(keep.begin(), keep.end()), torch::kLong);
}

// Random subset of `idx` of size k (deterministic given rng).
torch::Tensor Sample(const torch::Tensor& idx, int64_t k, std::mt19937* rng) {
  std::vector<int64_t> v(idx.data_ptr<int64_t>(), idx.data_ptr<int64_t>() + idx.numel());
  std::shuffle(v.begin(), v.end(), *rng);
  v.resize(std::min<int64_t>(k, v.size()));
  return torch::tensor(v, torch::kLong);
}

torch::Tensor SmoothL1Sum(const torch::Tensor& x, const torch::Tensor& y, double beta) {
  const auto d = (x - y).abs();
  return torch::where(d < beta, 0.5 * d * d / beta, d - 0.5 * beta).sum();
}
}  // namespace

torch::Tensor FasterRcnnImpl::Proposals(const RpnOutput& rpn, int width, int height, bool training,
                                        int max_proposals) {
  torch::NoGradGuard no_grad;
  const int pre = training ? config_.rpn_pre_nms_train : config_.rpn_pre_nms_test;
  const int post = training ? config_.rpn_post_nms_train
                            : (max_proposals > 0 ? max_proposals : config_.rpn_post_nms_test);
  // The `pre` best anchors of each level (a pyramid's fine levels would otherwise crowd out the
  // coarse ones), then one NMS over all levels.
  std::vector<torch::Tensor> picked;
  int64_t offset = 0;
  for (const int64_t n : rpn.level_sizes) {
    const int64_t k = std::min<int64_t>(pre, n);
    const torch::Tensor top = std::get<1>(rpn.logits.narrow(0, offset, n).topk(k)) + offset;
    picked.push_back(top);
    offset += n;
  }
  torch::Tensor idx = torch::cat(picked);
  if (rpn.level_sizes.size() > 1)
    idx = idx.index({std::get<1>(rpn.logits.index({idx}).sort(0, true))});
  torch::Tensor boxes = ClipBoxes(
      DecodeBoxes(rpn.deltas.index({idx}), rpn.anchors.index({idx}), {1, 1, 1, 1}), width, height);
  const auto w = boxes.select(1, 2) - boxes.select(1, 0),
             h = boxes.select(1, 3) - boxes.select(1, 1);
  const torch::Tensor ok =
      torch::nonzero((w >= config_.rpn_min_size) & (h >= config_.rpn_min_size)).squeeze(1);
  boxes = boxes.index({ok});
  const torch::Tensor keep = Nms(boxes, static_cast<float>(config_.rpn_nms_iou), post);
  return boxes.index({keep});
}

FasterRcnnImpl::RpnOutput FasterRcnnImpl::Rpn(const FeatureMaps& f) {
  const int a = config_.anchors.NumAnchorsPerCell();
  RpnOutput out;
  std::vector<torch::Tensor> logits, deltas, anchors;
  for (std::size_t l = 0; l < f.maps.size(); ++l) {
    const torch::Tensor& feat = f.maps[l];
    const int fh = static_cast<int>(feat.size(2)), fw = static_cast<int>(feat.size(3));
    const torch::Tensor t = torch::relu(rpn_conv_(feat));
    logits.push_back(rpn_cls_(t).permute({0, 2, 3, 1}).reshape({-1}));
    deltas.push_back(rpn_box_(t).view({1, a, 4, fh, fw}).permute({0, 3, 4, 1, 2}).reshape({-1, 4}));
    anchors.push_back(Anchors(static_cast<int>(l), f.strides[l], fw, fh));
    out.level_sizes.push_back(logits.back().size(0));
  }
  out.logits = logits.size() == 1 ? logits[0] : torch::cat(logits);
  out.deltas = deltas.size() == 1 ? deltas[0] : torch::cat(deltas);
  out.anchors = anchors.size() == 1 ? anchors[0] : torch::cat(anchors);
  return out;
}

FasterRcnnImpl::RpnTargets FasterRcnnImpl::RpnLabels(const torch::Tensor& anchors,
                                                     const torch::Tensor& gt,
                                                     const torch::Tensor& ignored) const {
  const int64_t g = gt.size(0);
  // Plain index tensors, no gradient.
  torch::Tensor labels = torch::full({anchors.size(0)}, -1, torch::kLong);
  torch::Tensor matched = torch::zeros({anchors.size(0)}, torch::kLong);
  if (g > 0) {
    const torch::Tensor iou = BoxIouMatrix(anchors, gt);
    const auto [max_iou, arg] = iou.max(1);
    matched = arg;
    labels.index_put_({max_iou < config_.rpn_negative_iou}, 0);
    labels.index_put_({max_iou >= config_.rpn_positive_iou}, 1);
    const torch::Tensor gt_max = std::get<0>(iou.max(0));
    const torch::Tensor best = ((iou == gt_max.unsqueeze(0)) & (gt_max.unsqueeze(0) > 0)).any(1);
    labels.index_put_({best}, 1);
  } else {
    labels.fill_(0);
  }
  if (ignored.size(0) > 0) {
    const torch::Tensor near_ignored = std::get<0>(BoxIouMatrix(anchors, ignored).max(1)) >= 0.5;
    labels.index_put_({near_ignored & (labels == 0)}, -1);
  }
  return {labels, matched};
}

void FasterRcnnImpl::RpnLoss(const RpnOutput& rpn, const RpnTargets& targets,
                             const torch::Tensor& gt, std::mt19937* rng,
                             DetectionLosses* losses) const {
  const torch::Tensor& logits = rpn.logits;
  const torch::Tensor& deltas = rpn.deltas;
  const torch::Tensor& anchors = rpn.anchors;
  const torch::Tensor& labels = targets.labels;
  const torch::Tensor& matched = targets.matched;
  const int max_pos = static_cast<int>(config_.rpn_batch * config_.rpn_positive_fraction);
  const torch::Tensor pos = Sample(torch::nonzero(labels == 1).squeeze(1), max_pos, rng);
  const torch::Tensor neg =
      Sample(torch::nonzero(labels == 0).squeeze(1), config_.rpn_batch - pos.size(0), rng);
  const torch::Tensor sampled = torch::cat({pos, neg});
  const double num_sampled = std::max<int64_t>(1, sampled.size(0));
  losses->rpn_cls = torch::binary_cross_entropy_with_logits(
      logits.index({sampled}), labels.index({sampled}).to(torch::kFloat));
  if (pos.size(0) > 0) {
    const torch::Tensor target =
        EncodeBoxes(gt.index({matched.index({pos})}), anchors.index({pos}), {1, 1, 1, 1});
    losses->rpn_box = SmoothL1Sum(deltas.index({pos}), target, 1.0 / 9.0) / num_sampled;
  } else {
    losses->rpn_box = deltas.sum() * 0.0;
  }
}

FasterRcnnImpl::RoiSample FasterRcnnImpl::SampleRois(const RpnOutput& rpn, int width, int height,
                                                     const torch::Tensor& gt,
                                                     const torch::Tensor& keep_gt,
                                                     const torch::Tensor& ignored,
                                                     std::mt19937* rng) {
  const int64_t g = gt.size(0);
  // Proposals (no gradient) + ground truth -> sampled RoIs.
  torch::Tensor props = Proposals(rpn, width, height, true);
  if (g > 0) props = torch::cat({props, gt});
  RoiSample out;
  torch::NoGradGuard no_grad;
  torch::Tensor fg_idx, bg_idx, arg;
  if (g > 0) {
    const auto [max_iou, a2] = BoxIouMatrix(props, gt).max(1);
    arg = a2;
    torch::Tensor bg_mask = max_iou < config_.roi_foreground_iou;
    if (ignored.size(0) > 0) bg_mask &= std::get<0>(BoxIouMatrix(props, ignored).max(1)) < 0.5;
    fg_idx = torch::nonzero(max_iou >= config_.roi_foreground_iou).squeeze(1);
    bg_idx = torch::nonzero(bg_mask).squeeze(1);
  } else {
    fg_idx = torch::zeros({0}, torch::kLong);
    bg_idx = torch::arange(props.size(0), torch::kLong);
  }
  const int max_fg =
      static_cast<int>(std::lround(config_.roi_batch * config_.roi_positive_fraction));
  const torch::Tensor fg = Sample(fg_idx, max_fg, rng);
  const torch::Tensor bg = Sample(bg_idx, config_.roi_batch - fg.size(0), rng);
  const torch::Tensor sel = torch::cat({fg, bg});
  out.rois = props.index({sel});
  out.labels = torch::cat(
      {torch::ones({fg.size(0)}, torch::kLong), torch::zeros({bg.size(0)}, torch::kLong)});
  out.targets = fg.size(0) > 0 ? EncodeBoxes(gt.index({arg.index({fg})}), props.index({fg}),
                                             config_.box_weights)
                               : torch::zeros({0, 4});
  out.fg_gt = fg.size(0) > 0 ? keep_gt.index({arg.index({fg})}) : torch::zeros({0}, torch::kLong);
  return out;
}

void FasterRcnnImpl::HeadLoss(const FeatureMaps& features, const RoiSample& sample,
                              DetectionLosses* losses) {
  const torch::Tensor head = HeadFeatures(Pool(features, sample.rois));
  const torch::Tensor cls = cls_score_(head), box = bbox_pred_(head);
  losses->head_cls = torch::nn::functional::cross_entropy(cls, sample.labels);
  const int64_t nfg = sample.targets.size(0);
  if (nfg > 0) {
    losses->head_box = SmoothL1Sum(box.index({Slice(0, nfg), Slice(4, 8)}), sample.targets,
                                   config_.head_box_beta) /
                       static_cast<double>(std::max<int64_t>(1, sample.rois.size(0)));
  } else {
    losses->head_box = box.sum() * 0.0;
  }
}

DetectionLosses FasterRcnnImpl::ForwardTrain(const torch::Tensor& image,
                                             const torch::Tensor& gt_all,
                                             const torch::Tensor& gt_ignore, std::mt19937* rng,
                                             const std::vector<std::vector<Polygon>>& gt_outlines) {
  const int height = static_cast<int>(image.size(2)), width = static_cast<int>(image.size(3));
  const FeatureMaps feat = Features(image);
  const RpnOutput rpn = Rpn(feat);

  const torch::Tensor keep_gt = torch::nonzero(gt_ignore.logical_not()).squeeze(1);
  const torch::Tensor gt = gt_all.index({keep_gt});
  const torch::Tensor ign = gt_all.index({torch::nonzero(gt_ignore).squeeze(1)});
  DetectionLosses losses;
  // 1. RPN labels, 2. RPN loss, 3. proposal sampling, 4. head loss, 5. mask loss.
  const RpnTargets rpn_targets = RpnLabels(rpn.anchors, gt, ign);
  RpnLoss(rpn, rpn_targets, gt, rng, &losses);
  const RoiSample sample = SampleRois(rpn, width, height, gt, keep_gt, ign, rng);
  HeadLoss(feat, sample, &losses);
  if (has_mask_head()) {
    const int64_t nfg = sample.targets.size(0);
    losses.mask = MaskLoss(feat, sample.rois.narrow(0, 0, nfg), sample.fg_gt, gt_outlines);
  }
  return losses;
}

torch::Tensor FasterRcnnImpl::MaskLoss(const FeatureMaps& feat, const torch::Tensor& fg_rois,
                                       const torch::Tensor& fg_gt,
                                       const std::vector<std::vector<Polygon>>& gt_outlines) {
  // The foreground RoIs whose ground truth has an outline (indices into the full gt list).
  std::vector<int64_t> keep;
  std::vector<const std::vector<Polygon>*> outlines;
  for (int64_t i = 0; i < fg_gt.size(0); ++i) {
    const int64_t g = fg_gt[i].item<int64_t>();
    if (g < static_cast<int64_t>(gt_outlines.size()) && !gt_outlines[g].empty()) {
      keep.push_back(i);
      outlines.push_back(&gt_outlines[g]);
    }
  }
  if (keep.empty()) return torch::zeros({});
  const torch::Tensor boxes = fg_rois.index({torch::tensor(keep, torch::kLong)});
  const int size = 2 * config_.mask_pool_size;
  const torch::Tensor logits = mask_head_(Pool(feat, boxes, config_.mask_pool_size));
  return torch::binary_cross_entropy_with_logits(logits, MaskTargets(outlines, boxes, size));
}

torch::Tensor FasterRcnnImpl::MaskProbabilities(const FeatureMaps& features,
                                                const torch::Tensor& boxes) {
  SKYSWEEP_CHECK(has_mask_head());
  torch::NoGradGuard no_grad;
  if (boxes.size(0) == 0) {
    const int s = 2 * config_.mask_pool_size;
    return torch::zeros({0, s, s});
  }
  const torch::Tensor pooled = Pool(features, boxes, config_.mask_pool_size);
  const int64_t n = pooled.size(0), bucket = MaskBatchBucket(n);
  if (bucket == n) return torch::sigmoid(mask_head_(pooled));
  const torch::Tensor padded =
      torch::cat({pooled, torch::zeros({bucket - n, pooled.size(1), pooled.size(2), pooled.size(3)},
                                       pooled.options())})
          .contiguous(pooled.suggest_memory_format());
  return torch::sigmoid(mask_head_(padded).narrow(0, 0, n));
}

int64_t MaskBatchBucket(int64_t n) {
  int64_t bucket = 8;
  while (bucket < n) bucket *= 2;
  return bucket;
}

std::pair<torch::Tensor, torch::Tensor> FasterRcnnImpl::ForwardTest(const torch::Tensor& image,
                                                                    float min_score,
                                                                    int max_proposals,
                                                                    FeatureMaps* features) {
  torch::NoGradGuard no_grad;
  const int height = static_cast<int>(image.size(2)), width = static_cast<int>(image.size(3));
  const FeatureMaps feat = Features(image);
  if (features != nullptr) *features = feat;
  const RpnOutput rpn = Rpn(feat);
  const torch::Tensor props = Proposals(rpn, width, height, false, max_proposals);
  if (props.size(0) == 0) return {torch::zeros({0, 4}), torch::zeros({0})};
  const torch::Tensor head = HeadFeatures(Pool(feat, props));
  const torch::Tensor prob = torch::softmax(cls_score_(head), 1).select(1, 1);
  const torch::Tensor box = ClipBoxes(
      DecodeBoxes(bbox_pred_(head).index({Slice(), Slice(4, 8)}), props, config_.box_weights),
      width, height);
  const torch::Tensor keep = torch::nonzero(prob >= min_score).squeeze(1);
  return {box.index({keep}).contiguous(), prob.index({keep}).contiguous()};
}

}  // namespace skysweep::detect
