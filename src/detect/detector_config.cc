// DetectorConfig / DetectOptions: validation, JSON and enum names (LibTorch-free, see detector.h).
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/json_checked.h"
#include "skysweep/core/error.h"
#include "skysweep/detect/detector.h"

namespace skysweep::detect {

using ::skysweep::internal::JsonGet;
using ::skysweep::internal::JsonValue;

std::string_view ToString(BackboneType type) {
  switch (type) {
    case BackboneType::kResNet18:
      return "resnet18";
    case BackboneType::kVgg16:
      return "vgg16";
    case BackboneType::kMobileNetV3Large075:
      return "mobilenet_v3_large_075";
  }
  return "?";
}
BackboneType BackboneTypeFromString(std::string_view name) {
  if (name == "resnet18") return BackboneType::kResNet18;
  if (name == "vgg16") return BackboneType::kVgg16;
  if (name == "mobilenet_v3_large_075") return BackboneType::kMobileNetV3Large075;
  SKYSWEEP_FAIL() << "unknown backbone '" << name
                  << "' (expected resnet18, vgg16 or mobilenet_v3_large_075)";
}
std::string_view ToString(RoiPoolType type) { return type == RoiPoolType::kMax ? "max" : "align"; }
RoiPoolType RoiPoolTypeFromString(std::string_view name) {
  if (name == "max") return RoiPoolType::kMax;
  if (name == "align") return RoiPoolType::kAlign;
  SKYSWEEP_FAIL() << "unknown roi_pool '" << name << "' (expected max or align)";
}

std::string DetectorConfig::Validate() const {
  std::ostringstream os;
  os << anchors.Validate();
  const bool pyramid = backbone == BackboneType::kMobileNetV3Large075;
  if (!pyramid && anchors.stride != 16) os << "anchors.stride must be 16 for resnet18 and vgg16; ";
  if (pyramid && anchors.stride != 8)
    os << "anchors.stride must be 8 (the finest pyramid level) for " << ToString(backbone) << "; ";
  if (pyramid && roi_pool != RoiPoolType::kAlign)
    os << "roi_pool must be align for " << ToString(backbone) << "; ";
  if (pool_size < 2 || pool_size > 32) os << "pool_size must be in [2, 32]; ";
  if (align_sampling < 1 || align_sampling > 4) os << "align_sampling must be in [1, 4]; ";
  const int max_frozen = pyramid ? 17 : 4;
  if (frozen_blocks < 0 || frozen_blocks > max_frozen)
    os << "frozen_blocks must be in [0, " << max_frozen << "]; ";
  if (vgg_fc_dim < 64 || vgg_fc_dim > 4096) os << "vgg_fc_dim must be in [64, 4096]; ";
  if (fpn_channels < 16 || fpn_channels > 512) os << "fpn_channels must be in [16, 512]; ";
  if (box_head_dim < 64 || box_head_dim > 4096) os << "box_head_dim must be in [64, 4096]; ";
  if (mask_head && !pyramid)
    os << "mask_head needs the " << ToString(BackboneType::kMobileNetV3Large075) << " backbone; ";
  if (mask_pool_size < 4 || mask_pool_size > 32) os << "mask_pool_size must be in [4, 32]; ";
  if (!(hard_swish_scale > 0 && hard_swish_scale < 1)) os << "hard_swish_scale must be in (0, 1); ";
  if (input_long_side < 0 || input_long_side > 8192) os << "input_long_side must be in [0, 8192]; ";
  if (rpn_pre_nms_train < 1 || rpn_post_nms_train < 1 || rpn_pre_nms_test < 1 ||
      rpn_post_nms_test < 1)
    os << "rpn proposal counts must be >= 1; ";
  if (!(rpn_nms_iou > 0 && rpn_nms_iou <= 1)) os << "rpn_nms_iou must be in (0, 1]; ";
  if (!(rpn_min_size >= 0)) os << "rpn_min_size must be >= 0; ";
  if (rpn_batch < 2 || roi_batch < 2) os << "rpn_batch and roi_batch must be >= 2; ";
  if (!(head_box_beta > 0 && head_box_beta <= 1)) os << "head_box_beta must be in (0, 1]; ";
  if (fpn_canonical_level < 3 || fpn_canonical_level > 5)
    os << "fpn_canonical_level must be in [3, 5]; ";
  if (!(rpn_positive_fraction > 0 && rpn_positive_fraction <= 1))
    os << "rpn_positive_fraction must be in (0, 1]; ";
  if (!(roi_positive_fraction > 0 && roi_positive_fraction <= 1))
    os << "roi_positive_fraction must be in (0, 1]; ";
  if (!(rpn_negative_iou <= rpn_positive_iou))
    os << "rpn_negative_iou must be <= rpn_positive_iou; ";
  if (!(roi_foreground_iou > 0 && roi_foreground_iou < 1))
    os << "roi_foreground_iou must be in (0, 1); ";
  for (float w : box_weights)
    if (!(w > 0)) {
      os << "box_weights must be > 0; ";
      break;
    }
  for (float s : std)
    if (!(s > 0)) {
      os << "std must be > 0; ";
      break;
    }
  if (backbone == BackboneType::kVgg16 && pool_size != 7)
    os << "vgg16 needs pool_size 7 (fc6 input 512x7x7); ";
  return os.str();
}

std::string DetectorConfig::ToJson() const {
  nlohmann::json j;
  j["backbone"] = std::string(ToString(backbone));
  j["anchors"] = {
      {"stride", anchors.stride}, {"scales", anchors.scales}, {"ratios", anchors.ratios}};
  j["roi_pool"] = std::string(ToString(roi_pool));
  j["pool_size"] = pool_size;
  j["align_sampling"] = align_sampling;
  j["frozen_blocks"] = frozen_blocks;
  j["freeze_batchnorm"] = freeze_batchnorm;
  j["vgg_fc_dim"] = vgg_fc_dim;
  j["fpn_channels"] = fpn_channels;
  j["box_head_dim"] = box_head_dim;
  j["mask_head"] = mask_head;
  j["mask_pool_size"] = mask_pool_size;
  j["hard_swish_scale"] = hard_swish_scale;
  j["input_long_side"] = input_long_side;
  j["rpn_pre_nms_train"] = rpn_pre_nms_train;
  j["rpn_post_nms_train"] = rpn_post_nms_train;
  j["rpn_pre_nms_test"] = rpn_pre_nms_test;
  j["rpn_post_nms_test"] = rpn_post_nms_test;
  j["rpn_nms_iou"] = rpn_nms_iou;
  j["rpn_min_size"] = rpn_min_size;
  j["rpn_batch"] = rpn_batch;
  j["rpn_positive_fraction"] = rpn_positive_fraction;
  j["rpn_positive_iou"] = rpn_positive_iou;
  j["rpn_negative_iou"] = rpn_negative_iou;
  j["roi_batch"] = roi_batch;
  j["head_box_beta"] = head_box_beta;
  j["fpn_canonical_level"] = fpn_canonical_level;
  j["roi_positive_fraction"] = roi_positive_fraction;
  j["roi_foreground_iou"] = roi_foreground_iou;
  j["box_weights"] = box_weights;
  j["mean"] = mean;
  j["std"] = std;
  return j.dump(2);
}

DetectorConfig DetectorConfig::FromJson(const std::string& text, const std::string& source) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    SKYSWEEP_FAIL() << source << ": invalid JSON: " << e.what();
  }
  SKYSWEEP_REQUIRE(j.is_object()) << source << ": detector config must be a JSON object";
  DetectorConfig c;
  try {
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string& k = it.key();
      const auto& v = it.value();
      const std::string field = source + ": " + k;
      if (k == "backbone")
        c.backbone = BackboneTypeFromString(v.get<std::string>());
      else if (k == "anchors") {
        c.anchors.stride = JsonValue(v, "stride", c.anchors.stride);
        c.anchors.scales = JsonValue(v, "scales", c.anchors.scales);
        c.anchors.ratios = JsonValue(v, "ratios", c.anchors.ratios);
      } else if (k == "roi_pool")
        c.roi_pool = RoiPoolTypeFromString(v.get<std::string>());
      else if (k == "pool_size")
        c.pool_size = JsonGet<int>(v, field);
      else if (k == "align_sampling")
        c.align_sampling = JsonGet<int>(v, field);
      else if (k == "frozen_blocks")
        c.frozen_blocks = JsonGet<int>(v, field);
      else if (k == "freeze_batchnorm")
        c.freeze_batchnorm = v.get<bool>();
      else if (k == "vgg_fc_dim")
        c.vgg_fc_dim = JsonGet<int>(v, field);
      else if (k == "fpn_channels")
        c.fpn_channels = JsonGet<int>(v, field);
      else if (k == "box_head_dim")
        c.box_head_dim = JsonGet<int>(v, field);
      else if (k == "mask_head")
        c.mask_head = v.get<bool>();
      else if (k == "mask_pool_size")
        c.mask_pool_size = JsonGet<int>(v, field);
      else if (k == "hard_swish_scale")
        c.hard_swish_scale = JsonGet<float>(v, field);
      else if (k == "input_long_side")
        c.input_long_side = JsonGet<int>(v, field);
      else if (k == "rpn_pre_nms_train")
        c.rpn_pre_nms_train = JsonGet<int>(v, field);
      else if (k == "rpn_post_nms_train")
        c.rpn_post_nms_train = JsonGet<int>(v, field);
      else if (k == "rpn_pre_nms_test")
        c.rpn_pre_nms_test = JsonGet<int>(v, field);
      else if (k == "rpn_post_nms_test")
        c.rpn_post_nms_test = JsonGet<int>(v, field);
      else if (k == "rpn_nms_iou")
        c.rpn_nms_iou = v.get<double>();
      else if (k == "rpn_min_size")
        c.rpn_min_size = v.get<double>();
      else if (k == "rpn_batch")
        c.rpn_batch = JsonGet<int>(v, field);
      else if (k == "rpn_positive_fraction")
        c.rpn_positive_fraction = v.get<double>();
      else if (k == "rpn_positive_iou")
        c.rpn_positive_iou = v.get<double>();
      else if (k == "rpn_negative_iou")
        c.rpn_negative_iou = v.get<double>();
      else if (k == "roi_batch")
        c.roi_batch = JsonGet<int>(v, field);
      else if (k == "head_box_beta")
        c.head_box_beta = v.get<double>();
      else if (k == "fpn_canonical_level")
        c.fpn_canonical_level = JsonGet<int>(v, field);
      else if (k == "roi_positive_fraction")
        c.roi_positive_fraction = v.get<double>();
      else if (k == "roi_foreground_iou")
        c.roi_foreground_iou = v.get<double>();
      else if (k == "box_weights")
        c.box_weights = JsonGet<std::array<float, 4>>(v, field);
      else if (k == "mean")
        c.mean = JsonGet<std::array<float, 3>>(v, field);
      else if (k == "std")
        c.std = JsonGet<std::array<float, 3>>(v, field);
      else
        SKYSWEEP_FAIL() << source << ": unknown detector config field '" << k << "'";
    }
  } catch (const nlohmann::json::exception& e) {
    SKYSWEEP_FAIL() << source << ": bad detector config value: " << e.what();
  }
  const std::string error = c.Validate();
  SKYSWEEP_REQUIRE(error.empty()) << source << ": " << error;
  return c;
}

std::string DetectOptions::Validate() const {
  std::ostringstream os;
  if (!(scale >= 0 && scale <= 8)) os << "scale must be in [0, 8] (0 = the model's input size); ";
  if (input_long_side < 0 || input_long_side > 8192) os << "input_long_side must be in [0, 8192]; ";
  if (!(score_threshold >= 0 && score_threshold < 1)) os << "score_threshold must be in [0, 1); ";
  if (tile_width < 0 || tile_height < 0 || (tile_width > 0) != (tile_height > 0))
    os << "tile must be WxH with both > 0 (or none); ";
  if (tile_width > 0 && (tile_width < 64 || tile_height < 64))
    os << "tiles must be at least 64x64; ";
  if (tile_overlap < 0 || (tile_width > 0 && tile_overlap * 2 >= std::min(tile_width, tile_height)))
    os << "tile_overlap must be >= 0 and < half the tile side; ";
  if (max_detections < 1) os << "max_detections must be >= 1; ";
  if (max_proposals < 0) os << "max_proposals must be >= 0; ";
  if (num_threads < 0) os << "num_threads must be >= 0; ";
  if (!(mask_threshold > 0 && mask_threshold < 1)) os << "mask_threshold must be in (0, 1); ";
  os << nms.Validate();
  return os.str();
}

}  // namespace skysweep::detect
