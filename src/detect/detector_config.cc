// DetectorConfig / DetectOptions: validation, JSON and enum names (LibTorch-free, see detector.h).
#include <algorithm>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string_view>
#include <tuple>
#include <type_traits>
#include <utility>

#include "skysweep/core/error.h"
#include "skysweep/core/json_checked.h"
#include "skysweep/detect/detector.h"

namespace skysweep::detect {

using ::skysweep::internal::JsonValue;
using ::skysweep::internal::ParseJson;
using ::skysweep::internal::ReadMember;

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

namespace {

// The MobileNetV3 backbone is the one with a feature pyramid (FPN); the others have one level.
bool HasPyramid(const DetectorConfig& c) {
  return c.backbone == BackboneType::kMobileNetV3Large075;
}

// The anchors, the RoI pooling and the frozen blocks, as the backbone allows them.
FieldError ValidateBackbone(const DetectorConfig& c) {
  if (FieldError e = c.anchors.Validate().Prefixed("anchors"); !e.empty()) return e;
  const bool pyramid = HasPyramid(c);
  if (!pyramid && c.anchors.stride != 16) {
    return InvalidField("anchors.stride")
           << "= " << c.anchors.stride << " must be 16 for resnet18 and vgg16";
  }
  if (pyramid && c.anchors.stride != 8) {
    return InvalidField("anchors.stride")
           << "= " << c.anchors.stride << " must be 8 (the finest pyramid level) for "
           << ToString(c.backbone);
  }
  if (pyramid && c.roi_pool != RoiPoolType::kAlign) {
    return InvalidField("roi_pool") << "must be align for " << ToString(c.backbone);
  }
  if (c.pool_size < 2 || c.pool_size > 32) {
    return InvalidField("pool_size") << "= " << c.pool_size << " must be in [2, 32]";
  }
  if (c.backbone == BackboneType::kVgg16 && c.pool_size != 7) {
    return InvalidField("pool_size")
           << "= " << c.pool_size << " must be 7 for vgg16 (fc6 input 512x7x7)";
  }
  if (c.align_sampling < 1 || c.align_sampling > 4) {
    return InvalidField("align_sampling") << "= " << c.align_sampling << " must be in [1, 4]";
  }
  const int max_frozen = pyramid ? 17 : 4;
  if (c.frozen_blocks < 0 || c.frozen_blocks > max_frozen) {
    return InvalidField("frozen_blocks") << "= " << c.frozen_blocks << " must be in [0, "
                                         << max_frozen << "] for " << ToString(c.backbone);
  }
  return {};
}

// The widths of the heads, the mask head, the activation and the input size.
FieldError ValidateHeads(const DetectorConfig& c) {
  if (c.vgg_fc_dim < 64 || c.vgg_fc_dim > 4096) {
    return InvalidField("vgg_fc_dim") << "= " << c.vgg_fc_dim << " must be in [64, 4096]";
  }
  if (c.fpn_channels < 16 || c.fpn_channels > 512) {
    return InvalidField("fpn_channels") << "= " << c.fpn_channels << " must be in [16, 512]";
  }
  if (c.box_head_dim < 64 || c.box_head_dim > 4096) {
    return InvalidField("box_head_dim") << "= " << c.box_head_dim << " must be in [64, 4096]";
  }
  if (c.mask_head && !HasPyramid(c)) {
    return InvalidField("mask_head")
           << "needs the " << ToString(BackboneType::kMobileNetV3Large075) << " backbone";
  }
  if (c.mask_pool_size < 4 || c.mask_pool_size > 32) {
    return InvalidField("mask_pool_size") << "= " << c.mask_pool_size << " must be in [4, 32]";
  }
  if (!(c.hard_swish_scale > 0 && c.hard_swish_scale < 1)) {
    return InvalidField("hard_swish_scale") << "= " << c.hard_swish_scale << " must be in (0, 1)";
  }
  if (c.input_long_side < 0 || c.input_long_side > 8192) {
    return InvalidField("input_long_side") << "= " << c.input_long_side << " must be in [0, 8192]";
  }
  return {};
}

// The proposals of the RPN: how many before and after its NMS, the NMS IoU and the smallest side.
FieldError ValidateRpn(const DetectorConfig& c) {
  for (const auto& [name, count] : {std::pair{"rpn_pre_nms_train", c.rpn_pre_nms_train},
                                    std::pair{"rpn_post_nms_train", c.rpn_post_nms_train},
                                    std::pair{"rpn_pre_nms_test", c.rpn_pre_nms_test},
                                    std::pair{"rpn_post_nms_test", c.rpn_post_nms_test}}) {
    if (count < 1) return InvalidField(name) << "= " << count << " must be >= 1";
  }
  if (!(c.rpn_nms_iou > 0 && c.rpn_nms_iou <= 1)) {
    return InvalidField("rpn_nms_iou") << "= " << c.rpn_nms_iou << " must be in (0, 1]";
  }
  if (!(c.rpn_min_size >= 0)) {
    return InvalidField("rpn_min_size") << "= " << c.rpn_min_size << " must be >= 0";
  }
  return {};
}

// The training targets: the anchors and RoIs sampled per image, their IoU thresholds, the box
// loss and the pyramid level of a RoI.
FieldError ValidateTargets(const DetectorConfig& c) {
  if (c.rpn_batch < 2) return InvalidField("rpn_batch") << "= " << c.rpn_batch << " must be >= 2";
  if (c.roi_batch < 2) return InvalidField("roi_batch") << "= " << c.roi_batch << " must be >= 2";
  if (!(c.head_box_beta > 0 && c.head_box_beta <= 1)) {
    return InvalidField("head_box_beta") << "= " << c.head_box_beta << " must be in (0, 1]";
  }
  if (c.fpn_canonical_level < 3 || c.fpn_canonical_level > 5) {
    return InvalidField("fpn_canonical_level")
           << "= " << c.fpn_canonical_level << " must be in [3, 5]";
  }
  if (!(c.rpn_positive_fraction > 0 && c.rpn_positive_fraction <= 1)) {
    return InvalidField("rpn_positive_fraction")
           << "= " << c.rpn_positive_fraction << " must be in (0, 1]";
  }
  if (!(c.roi_positive_fraction > 0 && c.roi_positive_fraction <= 1)) {
    return InvalidField("roi_positive_fraction")
           << "= " << c.roi_positive_fraction << " must be in (0, 1]";
  }
  if (!(c.rpn_negative_iou <= c.rpn_positive_iou)) {
    return InvalidField("rpn_negative_iou")
           << "= " << c.rpn_negative_iou << " must be <= rpn_positive_iou = " << c.rpn_positive_iou;
  }
  if (!(c.roi_foreground_iou > 0 && c.roi_foreground_iou < 1)) {
    return InvalidField("roi_foreground_iou")
           << "= " << c.roi_foreground_iou << " must be in (0, 1)";
  }
  return {};
}

// The box-delta weights and the input normalisation's standard deviations.
FieldError ValidateScales(const DetectorConfig& c) {
  for (float w : c.box_weights) {
    if (!(w > 0)) return InvalidField("box_weights") << "must be > 0, has " << w;
  }
  for (float v : c.std) {
    if (!(v > 0)) return InvalidField("std") << "must be > 0, has " << v;
  }
  return {};
}

}  // namespace

FieldError DetectorConfig::Validate() const {
  for (auto* validate :
       {ValidateBackbone, ValidateHeads, ValidateRpn, ValidateTargets, ValidateScales}) {
    if (FieldError e = validate(*this); !e.empty()) return e;
  }
  return {};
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

namespace {

// Reads one key of a detector config into `c`; `field` names it in range errors ("file: key").
using ConfigReader = void (*)(DetectorConfig& c, const nlohmann::json& v, const std::string& field);

void ReadBackbone(DetectorConfig& c, const nlohmann::json& v, const std::string&) {
  c.backbone = BackboneTypeFromString(v.get<std::string>());
}

// The anchors are an object whose keys each default to the current value.
void ReadAnchors(DetectorConfig& c, const nlohmann::json& v, const std::string&) {
  c.anchors.stride = JsonValue(v, "stride", c.anchors.stride);
  c.anchors.scales = JsonValue(v, "scales", c.anchors.scales);
  c.anchors.ratios = JsonValue(v, "ratios", c.anchors.ratios);
}

void ReadRoiPool(DetectorConfig& c, const nlohmann::json& v, const std::string&) {
  c.roi_pool = RoiPoolTypeFromString(v.get<std::string>());
}

constexpr std::pair<std::string_view, ConfigReader> kConfigReaders[] = {
    {"backbone", ReadBackbone},
    {"anchors", ReadAnchors},
    {"roi_pool", ReadRoiPool},
    {"pool_size", ReadMember<&DetectorConfig::pool_size>},
    {"align_sampling", ReadMember<&DetectorConfig::align_sampling>},
    {"frozen_blocks", ReadMember<&DetectorConfig::frozen_blocks>},
    {"freeze_batchnorm", ReadMember<&DetectorConfig::freeze_batchnorm>},
    {"vgg_fc_dim", ReadMember<&DetectorConfig::vgg_fc_dim>},
    {"fpn_channels", ReadMember<&DetectorConfig::fpn_channels>},
    {"box_head_dim", ReadMember<&DetectorConfig::box_head_dim>},
    {"mask_head", ReadMember<&DetectorConfig::mask_head>},
    {"mask_pool_size", ReadMember<&DetectorConfig::mask_pool_size>},
    {"hard_swish_scale", ReadMember<&DetectorConfig::hard_swish_scale>},
    {"input_long_side", ReadMember<&DetectorConfig::input_long_side>},
    {"rpn_pre_nms_train", ReadMember<&DetectorConfig::rpn_pre_nms_train>},
    {"rpn_post_nms_train", ReadMember<&DetectorConfig::rpn_post_nms_train>},
    {"rpn_pre_nms_test", ReadMember<&DetectorConfig::rpn_pre_nms_test>},
    {"rpn_post_nms_test", ReadMember<&DetectorConfig::rpn_post_nms_test>},
    {"rpn_nms_iou", ReadMember<&DetectorConfig::rpn_nms_iou>},
    {"rpn_min_size", ReadMember<&DetectorConfig::rpn_min_size>},
    {"rpn_batch", ReadMember<&DetectorConfig::rpn_batch>},
    {"rpn_positive_fraction", ReadMember<&DetectorConfig::rpn_positive_fraction>},
    {"rpn_positive_iou", ReadMember<&DetectorConfig::rpn_positive_iou>},
    {"rpn_negative_iou", ReadMember<&DetectorConfig::rpn_negative_iou>},
    {"roi_batch", ReadMember<&DetectorConfig::roi_batch>},
    {"head_box_beta", ReadMember<&DetectorConfig::head_box_beta>},
    {"fpn_canonical_level", ReadMember<&DetectorConfig::fpn_canonical_level>},
    {"roi_positive_fraction", ReadMember<&DetectorConfig::roi_positive_fraction>},
    {"roi_foreground_iou", ReadMember<&DetectorConfig::roi_foreground_iou>},
    {"box_weights", ReadMember<&DetectorConfig::box_weights>},
    {"mean", ReadMember<&DetectorConfig::mean>},
    {"std", ReadMember<&DetectorConfig::std>},
};

}  // namespace

DetectorConfig DetectorConfig::FromJson(const std::string& text, const std::string& source) {
  const nlohmann::json j = ParseJson(text, source);
  SKYSWEEP_REQUIRE(j.is_object()) << source << ": detector config must be a JSON object";
  DetectorConfig c;
  try {
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string& k = it.key();
      const std::string field = source + ": " + k;
      const auto* reader = std::find_if(std::begin(kConfigReaders), std::end(kConfigReaders),
                                        [&](const auto& r) { return r.first == k; });
      if (reader == std::end(kConfigReaders)) {
        SKYSWEEP_FAIL() << source << ": unknown detector config field '" << k << "'";
      }
      reader->second(c, it.value(), field);
    }
  } catch (const nlohmann::json::exception& e) {
    SKYSWEEP_FAIL() << source << ": bad detector config value: " << e.what();
  }
  ThrowIfInvalid(c.Validate(), source);
  return c;
}

FieldError DetectOptions::Validate() const {
  if (!(scale >= 0 && scale <= 8)) {
    return InvalidField("scale") << "= " << scale
                                 << " must be in [0, 8] (0 = the model's input size)";
  }
  if (input_long_side < 0 || input_long_side > 8192) {
    return InvalidField("input_long_side") << "= " << input_long_side << " must be in [0, 8192]";
  }
  if (!(score_threshold >= 0 && score_threshold < 1)) {
    return InvalidField("score_threshold") << "= " << score_threshold << " must be in [0, 1)";
  }
  // A tile is both sides > 0 (at least 64), no tiling both 0.
  for (const auto& [name, side, other] : {std::tuple{"tile_width", tile_width, tile_height},
                                          std::tuple{"tile_height", tile_height, tile_width}}) {
    if (side < 0 || (side == 0 && other > 0)) {
      return InvalidField(name) << "= " << side << " must be > 0 when the other side is " << other
                                << " (or both 0: no tiles)";
    }
    if (side > 0 && side < 64) {
      return InvalidField(name) << "= " << side << " must be >= 64 (tiles of at least 64x64)";
    }
  }
  if (tile_overlap < 0 ||
      (tile_width > 0 && tile_overlap * 2 >= std::min(tile_width, tile_height))) {
    return InvalidField("tile_overlap")
           << "= " << tile_overlap << " must be >= 0 and below half the tile side";
  }
  if (max_detections < 1) {
    return InvalidField("max_detections") << "= " << max_detections << " must be >= 1";
  }
  if (max_proposals < 0) {
    return InvalidField("max_proposals") << "= " << max_proposals << " must be >= 0";
  }
  if (num_threads < 0) return InvalidField("num_threads") << "= " << num_threads << " must be >= 0";
  if (!(mask_threshold > 0 && mask_threshold < 1)) {
    return InvalidField("mask_threshold") << "= " << mask_threshold << " must be in (0, 1)";
  }
  return nms.Validate().Prefixed("nms");
}

}  // namespace skysweep::detect
