// The Faster R-CNN network as a LibTorch module (private to src/detect): backbones, RPN, RoI head,
// training losses (approximate joint training, Ren et al. 2015 Sec. 3.2) and raw inference.
// Parameter names follow torchvision under a one-word prefix ("backbone.", "roi_head.") so an
// ImageNet checkpoint maps by stripping the prefix.
#pragma once

#include <torch/torch.h>

#include <random>
#include <string>
#include <vector>

#include "mobilenet_v3.h"
#include "skysweep/core/image.h"
#include "skysweep/detect/detector.h"

namespace skysweep::detect {

// Tensor versions of box_coding.h (boxes [N, 4] x0, y0, x1, y1).
torch::Tensor EncodeBoxes(const torch::Tensor& boxes, const torch::Tensor& anchors,
                          const std::array<float, 4>& w);
torch::Tensor DecodeBoxes(const torch::Tensor& deltas, const torch::Tensor& anchors,
                          const std::array<float, 4>& w);
torch::Tensor BoxIouMatrix(const torch::Tensor& a, const torch::Tensor& b);  // [N, M]

// RGB / gray uint8 view -> normalised float [1, 3, H, W].
torch::Tensor ImageToTensor(ImageView<const std::uint8_t> image, const DetectorConfig& config);

struct DetectionLosses {
  torch::Tensor rpn_cls, rpn_box, head_cls, head_box;
  // Mask branch: mean per-cell binary cross-entropy over the foreground RoIs whose ground truth
  // has an outline; undefined without a mask head, 0 when no such RoI was sampled.
  torch::Tensor mask;
  torch::Tensor Total() const {
    const torch::Tensor t = rpn_cls + rpn_box + head_cls + head_box;
    return mask.defined() ? t + mask : t;
  }
};

// ResNet-18 conv1..layer3 (C4, 256 channels) or VGG-16 conv1_1..conv5_3 (512 channels), stride 16.
class BackboneImpl : public torch::nn::Module {
 public:
  explicit BackboneImpl(const DetectorConfig& config);
  torch::Tensor forward(torch::Tensor x);
  int channels() const { return channels_; }
  // Modules of the frozen blocks (config.frozen_blocks).
  std::vector<std::shared_ptr<torch::nn::Module>> FrozenModules(int frozen_blocks);

 private:
  BackboneType type_;
  int channels_ = 0;
  torch::nn::Conv2d conv1_{nullptr};
  torch::nn::BatchNorm2d bn1_{nullptr};
  torch::nn::Sequential layer1_{nullptr}, layer2_{nullptr}, layer3_{nullptr}, features_{nullptr};
};
TORCH_MODULE(Backbone);

// Feature pyramid (Lin et al., CVPR 2017) on the MobileNetV3 strides 8 / 16 / 32: 1x1 laterals,
// nearest-neighbour top-down sum, 3x3 smoothing; P6 = stride-2 subsampling of P5 (torchvision's
// LastLevelMaxPool). All levels have `channels` channels.
// Each input level is multiplied by a fixed factor (buffer `input_scale`, 1 by default) before
// its lateral: the folded backbone has no normalisation, and its stride-8 output has an RMS of
// ~17 against ~0.3 at stride 32; SetInputScales() brings every level to RMS 1 (a data-dependent
// initialisation done once when training starts from a pretrained backbone).
class FpnImpl : public torch::nn::Module {
 public:
  FpnImpl(const std::vector<int>& in_channels, int channels);
  std::vector<torch::Tensor> forward(const std::vector<torch::Tensor>& c);  // {P3, P4, P5, P6}
  // input_scale[l] = 1 / RMS of level l over `samples` (each a backbone output list).
  void SetInputScales(const std::vector<std::vector<torch::Tensor>>& samples);
  torch::Tensor input_scale;

 private:
  std::vector<torch::nn::Conv2d> lateral_, output_;
};
TORCH_MODULE(Fpn);

// The feature maps the RPN and the RoI head see, finest first, with their strides in input px.
struct FeatureMaps {
  std::vector<torch::Tensor> maps;  // each [1, C, H_l, W_l]
  std::vector<int> strides;
};

// ResNet-18 layer4 + global average pooling (512), VGG-16 fc6, fc7 (4096), or (MobileNetV3 FPN)
// two fully connected layers of box_head_dim ("TwoMLPHead").
class RoiHeadImpl : public torch::nn::Module {
 public:
  explicit RoiHeadImpl(const DetectorConfig& config, int in_channels);
  torch::Tensor forward(torch::Tensor pooled);  // [R, C, P, P] -> [R, D]
  int dim() const { return dim_; }

 private:
  BackboneType type_;
  int dim_ = 0;
  torch::nn::Sequential layer4_{nullptr}, classifier_{nullptr};
};
TORCH_MODULE(RoiHead);

// Mask R-CNN's mask branch (He et al. 2017; torchvision MaskRCNNHeads + MaskRCNNPredictor with
// one class): four 3x3 conv + ReLU of `channels`, a 2x2 stride-2 transposed conv + ReLU, a 1x1
// conv to one logit. [R, C, P, P] -> [R, 2P, 2P].
class MaskHeadImpl : public torch::nn::Module {
 public:
  explicit MaskHeadImpl(int channels);
  torch::Tensor forward(torch::Tensor pooled);

 private:
  std::vector<torch::nn::Conv2d> convs_;
  torch::nn::ConvTranspose2d upsample_{nullptr};
  torch::nn::Conv2d logits_{nullptr};
};
TORCH_MODULE(MaskHead);

// Mask targets of the mask branch: the outline rasterised (pixel centres inside, roi_mask.h) on
// the size x size grid that divides each box, 1 inside, 0 outside. boxes [R, 4] -> [R, size, size].
// The batch size the mask head runs at for n boxes: the next of 8, 16, 32, ... (rows beyond n are
// zeros, and dropped). oneDNN creates the kernels of a convolution per input shape, which costs
// the six layers of the mask head tens of ms; with the kept-box count changing from frame to frame
// a run would pay that on most calls. Rows are independent, so the padding changes no result.
int64_t MaskBatchBucket(int64_t n);

torch::Tensor MaskTargets(const std::vector<const std::vector<Polygon>*>& outlines,
                          const torch::Tensor& boxes, int size);

class FasterRcnnImpl : public torch::nn::Module {
 public:
  explicit FasterRcnnImpl(const DetectorConfig& config);

  // image [1, 3, H, W] normalised; gt [G, 4] boxes in its pixels; gt_ignore [G] bool;
  // gt_outlines: G outlines in the same pixels (an empty one = no mask for that box), used by the
  // mask branch; empty = none known.
  DetectionLosses ForwardTrain(const torch::Tensor& image, const torch::Tensor& gt,
                               const torch::Tensor& gt_ignore, std::mt19937* rng,
                               const std::vector<std::vector<Polygon>>& gt_outlines = {});
  // Class-1 boxes [N, 4] (clipped to the image) and scores [N] before NMS, score >= min_score.
  // max_proposals > 0 overrides config.rpn_post_nms_test (the RoI head dominates CPU time).
  // `features` (may be nullptr) receives the feature maps, for MaskProbabilities().
  std::pair<torch::Tensor, torch::Tensor> ForwardTest(const torch::Tensor& image, float min_score,
                                                      int max_proposals = 0,
                                                      FeatureMaps* features = nullptr);
  // The mask branch's per-cell building probability for boxes [R, 4] in the features' image
  // pixels: [R, S, S] with S = 2 mask_pool_size (cell (i, j) covers the (i, j)-th of S x S equal
  // parts of the box). Requires config.mask_head.
  torch::Tensor MaskProbabilities(const FeatureMaps& features, const torch::Tensor& boxes);
  bool has_mask_head() const { return !mask_head_.is_empty(); }
  // Freezes every parameter but the mask branch's (training it on a trained detector).
  void FreezeAllButMaskHead();

  // train(on) that keeps frozen parts (and frozen BatchNorm) in eval mode.
  void SetTraining(bool on);
  // Parameters that receive gradients (the frozen blocks excluded).
  std::vector<torch::Tensor> TrainableParameters();
  // The same split into the backbone's and the rest (pyramid, RPN, heads).
  std::pair<std::vector<torch::Tensor>, std::vector<torch::Tensor>> TrainableParameterGroups();
  const DetectorConfig& config() const { return config_; }

  FeatureMaps Features(const torch::Tensor& image);
  torch::Tensor HeadFeatures(const torch::Tensor& pooled);  // [R, D]
  // RoI features [R, C, P, P] (P = pool_size, 0 = config.pool_size); with a pyramid each RoI reads
  // the level of its size (FPN Eq. 1).
  torch::Tensor Pool(const FeatureMaps& features, const torch::Tensor& rois, int pool_size = 0);
  // The MobileNetV3 backbone (nullptr for the C4 backbones): the importer fills it.
  MobileNetV3 mobilenet() { return mobilenet_; }
  Fpn fpn() { return fpn_; }

 private:
  torch::Tensor Anchors(int level, int stride, int feat_w, int feat_h);
  // The RPN on every level: objectness logits [N], box deltas [N, 4] and anchors [N, 4], levels
  // concatenated, each in (y, x, anchor) order; level_sizes[l] = anchors of level l.
  struct RpnOutput {
    torch::Tensor logits, deltas, anchors;
    std::vector<int64_t> level_sizes;
  };
  RpnOutput Rpn(const FeatureMaps& features);
  // Mask loss over the foreground RoIs (fg_gt: their ground truth's index in gt_outlines).
  torch::Tensor MaskLoss(const FeatureMaps& features, const torch::Tensor& fg_rois,
                         const torch::Tensor& fg_gt,
                         const std::vector<std::vector<Polygon>>& gt_outlines);
  torch::Tensor Proposals(const RpnOutput& rpn, int width, int height, bool training,
                          int max_proposals = 0);

  // ForwardTrain's steps, in order (they draw from its rng in that order).
  // RPN targets per anchor: labels 1 (object), 0 (background) or -1 (not trained: between the IoU
  // thresholds or near an ignored box), and matched, the index in gt of its best-overlapping box.
  struct RpnTargets {
    torch::Tensor labels, matched;
  };
  RpnTargets RpnLabels(const torch::Tensor& anchors, const torch::Tensor& gt,
                       const torch::Tensor& ignored) const;
  // Objectness and box losses over rpn_batch anchors sampled from the targets.
  void RpnLoss(const RpnOutput& rpn, const RpnTargets& targets, const torch::Tensor& gt,
               std::mt19937* rng, DetectionLosses* losses) const;
  // The head's training RoIs (proposals + ground truth, roi_batch sampled, foreground first):
  // labels [R], box targets [F, 4] of the F foreground RoIs and fg_gt [F], the index of each
  // one's ground truth in ForwardTrain's gt (ignored boxes counted); keep_gt: the not-ignored
  // boxes' indices there.
  struct RoiSample {
    torch::Tensor rois, labels, targets, fg_gt;
  };
  RoiSample SampleRois(const RpnOutput& rpn, int width, int height, const torch::Tensor& gt,
                       const torch::Tensor& keep_gt, const torch::Tensor& ignored,
                       std::mt19937* rng);
  // Classification and box losses of the RoI head on the sampled RoIs.
  void HeadLoss(const FeatureMaps& features, const RoiSample& sample, DetectionLosses* losses);

  DetectorConfig config_;
  Backbone backbone_{nullptr};
  MobileNetV3 mobilenet_{nullptr};
  Fpn fpn_{nullptr};
  RoiHead roi_head_{nullptr};
  torch::nn::Conv2d rpn_conv_{nullptr}, rpn_cls_{nullptr}, rpn_box_{nullptr};
  torch::nn::Linear cls_score_{nullptr}, bbox_pred_{nullptr};
  MaskHead mask_head_{nullptr};
  std::vector<std::shared_ptr<torch::nn::Module>> frozen_;
  std::vector<std::shared_ptr<torch::nn::Module>> batchnorms_;
  struct AnchorCache {
    torch::Tensor anchors;
    int w = -1, h = -1;
  };
  std::vector<AnchorCache> anchor_cache_;
};
TORCH_MODULE(FasterRcnn);

}  // namespace skysweep::detect
