// TrainOptions / DatasetSpec: validation, JSON round trip, data set loading (LibTorch-free).
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/json_checked.h"
#include "skysweep/core/error.h"
#include "skysweep/detect/training.h"

namespace skysweep::detect {

using ::skysweep::internal::JsonGet;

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

std::string DatasetSpec::Validate() const {
  std::ostringstream os;
  const std::string n = "dataset '" + name + "': ";
  if (annotations.empty()) os << n << "annotations must be set; ";
  if (type == DatasetType::kBoxCsv && (images.empty() || regions.empty()))
    os << n << "box_csv needs images (the image file) and regions; ";
  if (!(min_area >= 0)) os << n << "min_area must be >= 0; ";
  if (scales.empty()) os << n << "scales must not be empty; ";
  for (double s : scales)
    if (!(s > 0 && s <= 4)) {
      os << n << "scales must be in (0, 4]; ";
      break;
    }
  if (!(weight > 0)) os << n << "weight must be > 0; ";
  if (tile_width < 0 || tile_height < 0 || (tile_width > 0) != (tile_height > 0))
    os << n << "tile must be both > 0 or both 0; ";
  return os.str();
}

std::vector<DetectionSample> LoadDataset(const DatasetSpec& spec) {
  const std::string error = spec.Validate();
  SKYSWEEP_REQUIRE(error.empty()) << error;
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
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    SKYSWEEP_FAIL() << source << ": invalid JSON: " << e.what();
  }
  SKYSWEEP_REQUIRE(j.is_object()) << source << ": a data set must be a JSON object";
  try {
    const DatasetSpec d = SpecFromJson(j, source);
    const std::string error = d.Validate();
    SKYSWEEP_REQUIRE(error.empty()) << source << ": " << error;
    return d;
  } catch (const nlohmann::json::exception& e) {
    SKYSWEEP_FAIL() << source << ": bad data set value: " << e.what();
  }
}

std::string TrainOptions::Validate() const {
  std::ostringstream os;
  const std::string m = model.Validate();
  if (!m.empty()) os << "model: " << m;
  if (datasets.empty()) os << "datasets must not be empty; ";
  for (const auto& d : datasets) os << d.Validate();
  if (output_model.empty()) os << "output_model must be set; ";
  if (iterations < 1) os << "iterations must be >= 1; ";
  if (!(base_lr > 0)) os << "base_lr must be > 0; ";
  if (!(momentum >= 0 && momentum < 1)) os << "momentum must be in [0, 1); ";
  if (!(weight_decay >= 0)) os << "weight_decay must be >= 0; ";
  if (warmup_iterations < 0) os << "warmup_iterations must be >= 0; ";
  if (!(warmup_factor > 0 && warmup_factor <= 1)) os << "warmup_factor must be in (0, 1]; ";
  if (!(lr_gamma > 0 && lr_gamma <= 1)) os << "lr_gamma must be in (0, 1]; ";
  if (!(grad_clip >= 0)) os << "grad_clip must be >= 0; ";
  if (!(backbone_lr_factor > 0 && backbone_lr_factor <= 1))
    os << "backbone_lr_factor must be in (0, 1]; ";
  if (max_side < 64) os << "max_side must be >= 64; ";
  if (checkpoint_every < 1) os << "checkpoint_every must be >= 1; ";
  if (num_threads < 1) os << "num_threads must be >= 1; ";
  if (log_every < 1) os << "log_every must be >= 1; ";
  if (!pretrained.empty() && !init_model.empty()) os << "pretrained and init_model are exclusive; ";
  if (!(time_limit_s >= 0)) os << "time_limit_s must be >= 0; ";
  if (train_mask_head_only && !model.mask_head)
    os << "train_mask_head_only needs model.mask_head = true; ";
  if (!(color_jitter >= 0 && color_jitter < 1)) os << "color_jitter must be in [0, 1); ";
  if (!(gray_probability >= 0 && gray_probability <= 1))
    os << "gray_probability must be in [0, 1]; ";
  return os.str();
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

TrainOptions TrainOptions::FromJson(const std::string& text, const std::string& source) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    SKYSWEEP_FAIL() << source << ": invalid JSON: " << e.what();
  }
  SKYSWEEP_REQUIRE(j.is_object()) << source << ": training config must be a JSON object";
  TrainOptions o;
  try {
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string& k = it.key();
      const auto& v = it.value();
      const std::string field = source + ": " + k;
      if (k == "model")
        o.model = DetectorConfig::FromJson(v.dump(), source + ":model");
      else if (k == "datasets") {
        for (std::size_t i = 0; i < v.size(); ++i)
          o.datasets.push_back(SpecFromJson(v[i], source + ":datasets[" + std::to_string(i) + "]"));
      } else if (k == "output_model")
        o.output_model = v.get<std::string>();
      else if (k == "work_dir")
        o.work_dir = v.get<std::string>();
      else if (k == "pretrained")
        o.pretrained = v.get<std::string>();
      else if (k == "init_model")
        o.init_model = v.get<std::string>();
      else if (k == "iterations")
        o.iterations = JsonGet<int>(v, field);
      else if (k == "base_lr")
        o.base_lr = v.get<double>();
      else if (k == "momentum")
        o.momentum = v.get<double>();
      else if (k == "weight_decay")
        o.weight_decay = v.get<double>();
      else if (k == "warmup_iterations")
        o.warmup_iterations = JsonGet<int>(v, field);
      else if (k == "warmup_factor")
        o.warmup_factor = v.get<double>();
      else if (k == "lr_steps")
        o.lr_steps = JsonGet<std::vector<int>>(v, field);
      else if (k == "lr_gamma")
        o.lr_gamma = v.get<double>();
      else if (k == "grad_clip")
        o.grad_clip = v.get<double>();
      else if (k == "backbone_lr_factor")
        o.backbone_lr_factor = v.get<double>();
      else if (k == "plain_folded_steps")
        o.plain_folded_steps = v.get<bool>();
      else if (k == "seed")
        o.seed = JsonGet<unsigned>(v, field);
      else if (k == "flip")
        o.flip = v.get<bool>();
      else if (k == "rotate90")
        o.rotate90 = v.get<bool>();
      else if (k == "color_jitter")
        o.color_jitter = JsonGet<double>(v, field);
      else if (k == "gray_probability")
        o.gray_probability = JsonGet<double>(v, field);
      else if (k == "max_side")
        o.max_side = JsonGet<int>(v, field);
      else if (k == "checkpoint_every")
        o.checkpoint_every = JsonGet<int>(v, field);
      else if (k == "resume")
        o.resume = v.get<bool>();
      else if (k == "num_threads")
        o.num_threads = JsonGet<int>(v, field);
      else if (k == "log_every")
        o.log_every = JsonGet<int>(v, field);
      else if (k == "time_limit_s")
        o.time_limit_s = v.get<double>();
      else if (k == "train_mask_head_only")
        o.train_mask_head_only = v.get<bool>();
      else
        SKYSWEEP_FAIL() << source << ": unknown training field '" << k << "'";
    }
  } catch (const nlohmann::json::exception& e) {
    SKYSWEEP_FAIL() << source << ": bad training config value: " << e.what();
  }
  const std::string error = o.Validate();
  SKYSWEEP_REQUIRE(error.empty()) << source << ": " << error;
  return o;
}

}  // namespace skysweep::detect
