// TrainOptions / DatasetSpec: validation, JSON round trip, data set loading (LibTorch-free).
#include <algorithm>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string_view>
#include <type_traits>
#include <utility>

#include "skysweep/core/error.h"
#include "skysweep/core/json_checked.h"
#include "skysweep/detect/training.h"

namespace skysweep::detect {

using ::skysweep::internal::JsonGet;
using ::skysweep::internal::ParseJson;
using ::skysweep::internal::ReadMember;

std::string_view ToString(DatasetType type) {
  switch (type) {
    case DatasetType::kCoco:
      return "coco";
    case DatasetType::kVoc:
      return "voc";
    case DatasetType::kCityscapes:
      return "cityscapes";
    case DatasetType::kBoxCsv:
      return "box_csv";
  }
  return "?";
}

DatasetType DatasetTypeFromString(std::string_view name) {
  if (name == "coco") return DatasetType::kCoco;
  if (name == "voc") return DatasetType::kVoc;
  if (name == "cityscapes") return DatasetType::kCityscapes;
  if (name == "box_csv") return DatasetType::kBoxCsv;
  SKYSWEEP_FAIL() << "unknown dataset type '" << name
                  << "' (expected coco, voc, cityscapes or box_csv)";
}

FieldError DatasetSpec::Validate() const {
  FieldError e;
  if (annotations.empty()) {
    e = {"annotations", "must be set"};
  } else if (type == DatasetType::kBoxCsv && images.empty()) {
    e = {"images", "must name the image file (box_csv)"};
  } else if (type == DatasetType::kBoxCsv && regions.empty()) {
    e = {"regions", "must not be empty (box_csv)"};
  } else if (!(min_area >= 0)) {
    e = InvalidField("min_area") << "= " << min_area << " must be >= 0";
  } else if (scales.empty()) {
    e = {"scales", "must not be empty"};
  } else if (!std::all_of(scales.begin(), scales.end(), [](double s) { return s > 0 && s <= 4; })) {
    e = {"scales", "must be in (0, 4]"};
  } else if (!(weight > 0)) {
    e = InvalidField("weight") << "= " << weight << " must be > 0";
  } else if (tile_width < 0 || (tile_width == 0) != (tile_height == 0)) {
    e = InvalidField("tile_width") << "= " << tile_width << " and tile_height = " << tile_height
                                   << " must be both > 0 or both 0";
  } else if (tile_height < 0) {
    e = InvalidField("tile_height") << "= " << tile_height << " must be >= 0";
  }
  if (!e.empty() && !name.empty()) e.detail += " (data set '" + name + "')";
  return e;
}

std::vector<DetectionSample> LoadDataset(const DatasetSpec& spec) {
  ThrowIfInvalid(spec.Validate());
  std::vector<DetectionSample> s;
  switch (spec.type) {
    case DatasetType::kCoco:
      s = ReadCocoDataset(spec.annotations, spec.images, spec.categories);
      break;
    case DatasetType::kVoc:
      s = ReadVocDataset(spec.annotations, spec.images, spec.categories);
      break;
    case DatasetType::kCityscapes:
      s = ReadCityscapesDataset(
          spec.annotations, spec.images,
          spec.categories.empty() ? std::vector<std::string>{"building"} : spec.categories);
      break;
    case DatasetType::kBoxCsv:
      return ReadBoxCsvRegions(spec.annotations, spec.images, spec.regions, spec.min_area);
  }
  if (spec.min_area > 0) {
    for (auto& x : s) {
      DetectionSample y = x;
      y.boxes.clear();
      y.ignore.clear();
      for (std::size_t k = 0; k < x.boxes.size(); ++k)
        if (x.boxes[k].area() >= spec.min_area) {
          y.boxes.push_back(x.boxes[k]);
          y.ignore.push_back(x.ignore[k]);
        }
      x = std::move(y);
    }
  }
  return s;
}

namespace {
nlohmann::json SpecToJson(const DatasetSpec& d) {
  nlohmann::json j;
  j["name"] = d.name;
  j["type"] = std::string(ToString(d.type));
  j["annotations"] = d.annotations;
  j["images"] = d.images;
  j["categories"] = d.categories;
  nlohmann::json regions = nlohmann::json::array();
  for (const auto& r : d.regions) regions.push_back({r.x0, r.y0, r.x1, r.y1});
  j["regions"] = regions;
  j["min_area"] = d.min_area;
  j["scales"] = d.scales;
  j["weight"] = d.weight;
  j["tile"] = {d.tile_width, d.tile_height};
  return j;
}

DatasetSpec SpecFromJson(const nlohmann::json& j, const std::string& where) {
  DatasetSpec d;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& k = it.key();
    const auto& v = it.value();
    const std::string field = where + ": " + k;
    if (k == "name")
      d.name = v.get<std::string>();
    else if (k == "type")
      d.type = DatasetTypeFromString(v.get<std::string>());
    else if (k == "annotations")
      d.annotations = v.get<std::string>();
    else if (k == "images")
      d.images = v.get<std::string>();
    else if (k == "categories")
      d.categories = v.get<std::vector<std::string>>();
    else if (k == "regions") {
      for (const auto& r : v) {
        SKYSWEEP_REQUIRE(r.is_array() && r.size() == 4)
            << where << ": regions entries are [x0, y0, x1, y1]";
        const auto c = JsonGet<std::array<int, 4>>(r, field);
        d.regions.push_back({c[0], c[1], c[2], c[3]});
      }
    } else if (k == "min_area")
      d.min_area = v.get<double>();
    else if (k == "scales")
      d.scales = JsonGet<std::vector<double>>(v, field);
    else if (k == "weight")
      d.weight = v.get<double>();
    else if (k == "tile") {
      SKYSWEEP_REQUIRE(v.is_array() && v.size() == 2) << where << ": tile is [width, height]";
      d.tile_width = JsonGet<int>(v[0], field);
      d.tile_height = JsonGet<int>(v[1], field);
    } else
      SKYSWEEP_FAIL() << where << ": unknown dataset field '" << k << "'";
  }
  return d;
}
}  // namespace

DatasetSpec DatasetSpecFromJson(const std::string& text, const std::string& source) {
  const nlohmann::json j = ParseJson(text, source);
  SKYSWEEP_REQUIRE(j.is_object()) << source << ": a data set must be a JSON object";
  try {
    const DatasetSpec d = SpecFromJson(j, source);
    ThrowIfInvalid(d.Validate(), source);
    return d;
  } catch (const nlohmann::json::exception& e) {
    SKYSWEEP_FAIL() << source << ": bad data set value: " << e.what();
  }
}

FieldError TrainOptions::Validate() const {
  if (FieldError e = model.Validate().Prefixed("model"); !e.empty()) return e;
  if (datasets.empty()) return {"datasets", "must not be empty"};
  for (std::size_t i = 0; i < datasets.size(); ++i) {
    FieldError e = datasets[i].Validate().Prefixed("datasets[" + std::to_string(i) + "]");
    if (!e.empty()) return e;
  }
  if (output_model.empty()) return {"output_model", "must be set"};
  if (iterations < 1) return InvalidField("iterations") << "= " << iterations << " must be >= 1";
  if (!(base_lr > 0)) return InvalidField("base_lr") << "= " << base_lr << " must be > 0";
  if (!(momentum >= 0 && momentum < 1)) {
    return InvalidField("momentum") << "= " << momentum << " must be in [0, 1)";
  }
  if (!(weight_decay >= 0)) {
    return InvalidField("weight_decay") << "= " << weight_decay << " must be >= 0";
  }
  if (warmup_iterations < 0) {
    return InvalidField("warmup_iterations") << "= " << warmup_iterations << " must be >= 0";
  }
  if (!(warmup_factor > 0 && warmup_factor <= 1)) {
    return InvalidField("warmup_factor") << "= " << warmup_factor << " must be in (0, 1]";
  }
  if (!(lr_gamma > 0 && lr_gamma <= 1)) {
    return InvalidField("lr_gamma") << "= " << lr_gamma << " must be in (0, 1]";
  }
  if (!(grad_clip >= 0)) return InvalidField("grad_clip") << "= " << grad_clip << " must be >= 0";
  if (!(backbone_lr_factor > 0 && backbone_lr_factor <= 1)) {
    return InvalidField("backbone_lr_factor") << "= " << backbone_lr_factor << " must be in (0, 1]";
  }
  if (max_side < 64) return InvalidField("max_side") << "= " << max_side << " must be >= 64";
  if (checkpoint_every < 1) {
    return InvalidField("checkpoint_every") << "= " << checkpoint_every << " must be >= 1";
  }
  if (num_threads < 1) return InvalidField("num_threads") << "= " << num_threads << " must be >= 1";
  if (log_every < 1) return InvalidField("log_every") << "= " << log_every << " must be >= 1";
  if (!pretrained.empty() && !init_model.empty()) {
    return {"init_model", "excludes pretrained (the weights come from one of them)"};
  }
  if (!(time_limit_s >= 0)) {
    return InvalidField("time_limit_s") << "= " << time_limit_s << " must be >= 0";
  }
  if (train_mask_head_only && !model.mask_head) {
    return {"train_mask_head_only", "needs model.mask_head = true"};
  }
  if (!(color_jitter >= 0 && color_jitter < 1)) {
    return InvalidField("color_jitter") << "= " << color_jitter << " must be in [0, 1)";
  }
  if (!(gray_probability >= 0 && gray_probability <= 1)) {
    return InvalidField("gray_probability") << "= " << gray_probability << " must be in [0, 1]";
  }
  return {};
}

std::string TrainOptions::ToJson() const {
  nlohmann::json j;
  j["model"] = nlohmann::json::parse(model.ToJson());
  j["datasets"] = nlohmann::json::array();
  for (const auto& d : datasets) j["datasets"].push_back(SpecToJson(d));
  j["output_model"] = output_model;
  j["work_dir"] = work_dir;
  j["pretrained"] = pretrained;
  j["init_model"] = init_model;
  j["iterations"] = iterations;
  j["base_lr"] = base_lr;
  j["momentum"] = momentum;
  j["weight_decay"] = weight_decay;
  j["warmup_iterations"] = warmup_iterations;
  j["warmup_factor"] = warmup_factor;
  j["lr_steps"] = lr_steps;
  j["lr_gamma"] = lr_gamma;
  j["grad_clip"] = grad_clip;
  j["backbone_lr_factor"] = backbone_lr_factor;
  j["plain_folded_steps"] = plain_folded_steps;
  j["seed"] = seed;
  j["flip"] = flip;
  j["rotate90"] = rotate90;
  j["color_jitter"] = color_jitter;
  j["gray_probability"] = gray_probability;
  j["max_side"] = max_side;
  j["checkpoint_every"] = checkpoint_every;
  j["resume"] = resume;
  j["num_threads"] = num_threads;
  j["log_every"] = log_every;
  j["time_limit_s"] = time_limit_s;
  j["train_mask_head_only"] = train_mask_head_only;
  return j.dump(2) + "\n";
}

namespace {

// Reads one key of a training config into `o`; `field` names it in range errors ("file: key"),
// `source` is the file, for the nested model and data sets.
using TrainReader = void (*)(TrainOptions& o, const nlohmann::json& v, const std::string& field,
                             const std::string& source);

void ReadModel(TrainOptions& o, const nlohmann::json& v, const std::string&,
               const std::string& source) {
  o.model = DetectorConfig::FromJson(v.dump(), source + ":model");
}

void ReadDatasets(TrainOptions& o, const nlohmann::json& v, const std::string&,
                  const std::string& source) {
  for (std::size_t i = 0; i < v.size(); ++i)
    o.datasets.push_back(SpecFromJson(v[i], source + ":datasets[" + std::to_string(i) + "]"));
}

constexpr std::pair<std::string_view, TrainReader> kTrainReaders[] = {
    {"model", ReadModel},
    {"datasets", ReadDatasets},
    {"output_model", ReadMember<&TrainOptions::output_model>},
    {"work_dir", ReadMember<&TrainOptions::work_dir>},
    {"pretrained", ReadMember<&TrainOptions::pretrained>},
    {"init_model", ReadMember<&TrainOptions::init_model>},
    {"iterations", ReadMember<&TrainOptions::iterations>},
    {"base_lr", ReadMember<&TrainOptions::base_lr>},
    {"momentum", ReadMember<&TrainOptions::momentum>},
    {"weight_decay", ReadMember<&TrainOptions::weight_decay>},
    {"warmup_iterations", ReadMember<&TrainOptions::warmup_iterations>},
    {"warmup_factor", ReadMember<&TrainOptions::warmup_factor>},
    {"lr_steps", ReadMember<&TrainOptions::lr_steps>},
    {"lr_gamma", ReadMember<&TrainOptions::lr_gamma>},
    {"grad_clip", ReadMember<&TrainOptions::grad_clip>},
    {"backbone_lr_factor", ReadMember<&TrainOptions::backbone_lr_factor>},
    {"plain_folded_steps", ReadMember<&TrainOptions::plain_folded_steps>},
    {"seed", ReadMember<&TrainOptions::seed>},
    {"flip", ReadMember<&TrainOptions::flip>},
    {"rotate90", ReadMember<&TrainOptions::rotate90>},
    {"color_jitter", ReadMember<&TrainOptions::color_jitter>},
    {"gray_probability", ReadMember<&TrainOptions::gray_probability>},
    {"max_side", ReadMember<&TrainOptions::max_side>},
    {"checkpoint_every", ReadMember<&TrainOptions::checkpoint_every>},
    {"resume", ReadMember<&TrainOptions::resume>},
    {"num_threads", ReadMember<&TrainOptions::num_threads>},
    {"log_every", ReadMember<&TrainOptions::log_every>},
    {"time_limit_s", ReadMember<&TrainOptions::time_limit_s>},
    {"train_mask_head_only", ReadMember<&TrainOptions::train_mask_head_only>},
};

}  // namespace

TrainOptions TrainOptions::FromJson(const std::string& text, const std::string& source) {
  const nlohmann::json j = ParseJson(text, source);
  SKYSWEEP_REQUIRE(j.is_object()) << source << ": training config must be a JSON object";
  TrainOptions o;
  try {
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string& k = it.key();
      const std::string field = source + ": " + k;
      const auto* reader = std::find_if(std::begin(kTrainReaders), std::end(kTrainReaders),
                                        [&](const auto& r) { return r.first == k; });
      if (reader == std::end(kTrainReaders)) {
        SKYSWEEP_FAIL() << source << ": unknown training field '" << k << "'";
      }
      reader->second(o, it.value(), field, source);
    }
  } catch (const nlohmann::json::exception& e) {
    SKYSWEEP_FAIL() << source << ": bad training config value: " << e.what();
  }
  ThrowIfInvalid(o.Validate(), source);
  return o;
}

}  // namespace skysweep::detect
