// RunOptions: validation, FollowMode and KeyFrameOutputs as strings, and the JSON round trip the
// CLI, Python (pickling) and the distributed jobs share.
#include <nlohmann/json.hpp>
#include <sstream>

#include "frame_input.h"
#include "skysweep/core/error.h"
#include "skysweep/core/json_checked.h"
#include "skysweep/pipeline/pipeline.h"

namespace skysweep::pipeline {

using nlohmann::json;

namespace {

// j[key] as a T (fallback when absent); a wrong type or range is an InputError naming the key.
template <typename T>
T Get(const json& j, const char* key, const T& fallback) {
  try {
    return internal::JsonValue(j, key, fallback);
  } catch (const json::exception& e) {
    throw InputError(key, std::string("is not a valid run option value: ") + e.what());
  }
}

}  // namespace

const char* ToString(FollowMode mode) {
  switch (mode) {
    case FollowMode::kOff:
      return "off";
    case FollowMode::kDirectory:
      return "dir";
    case FollowMode::kStdin:
      return "stdin";
  }
  return "off";
}

std::optional<FollowMode> FollowModeFromString(const std::string& name) {
  if (name == "off") return FollowMode::kOff;
  if (name == "dir") return FollowMode::kDirectory;
  if (name == "stdin") return FollowMode::kStdin;
  return std::nullopt;
}

std::string KeyFrameOutputs::ToString() const {
  std::string list;
  for (const auto& [name, on] :
       {std::pair{"depth", depth}, std::pair{"confidence", confidence}, std::pair{"ply", ply},
        std::pair{"png", png}, std::pair{"overlay", overlay}}) {
    if (!on) continue;
    if (!list.empty()) list += ',';
    list += name;
  }
  return list;
}

FieldError KeyFrameOutputs::FromString(const std::string& list, KeyFrameOutputs* outputs) {
  KeyFrameOutputs o;
  o.depth = o.confidence = o.ply = o.png = o.overlay = false;
  std::stringstream in(list);
  std::string name;
  int count = 0;
  while (std::getline(in, name, ',')) {
    if (name == "all") {
      o.depth = o.confidence = o.ply = o.png = o.overlay = true;
    } else if (name == "depth") {
      o.depth = true;
    } else if (name == "confidence") {
      o.confidence = true;
    } else if (name == "ply") {
      o.ply = true;
    } else if (name == "png") {
      o.png = true;
    } else if (name == "overlay") {
      o.overlay = true;
    } else {
      return {"outputs", "names an unknown output '" + name +
                             "' (expected a comma-separated list of depth, confidence, ply, png, "
                             "overlay, all)"};
    }
    ++count;
  }
  if (count == 0)
    return {"outputs", "is an empty list (rois.json is always written; name at least one)"};
  *outputs = o;
  return {};
}

FieldError RunOptions::Validate() const {
  if (sparse_dir.empty()) return {"sparse_dir", "is required"};
  if (images_dir.empty()) return {"images_dir", "is required"};
  if (out_dir.empty()) return {"out_dir", "is required"};
  if (key_every < 1) return InvalidField("key_every") << "= " << key_every << " must be >= 1";
  if (detect_every < 1 || detect_every > 1000) {
    return InvalidField("detect_every") << "= " << detect_every << " must be in [1, 1000]";
  }
  if (!(new_view_share >= 0 && new_view_share <= 1)) {
    return InvalidField("new_view_share") << "= " << new_view_share << " must be in [0, 1]";
  }
  if (!(score_threshold >= 0 && score_threshold < 1)) {
    return InvalidField("score_threshold") << "= " << score_threshold << " must be in [0, 1)";
  }
  if (!(detect_scale >= 0 && detect_scale <= 8)) {
    return InvalidField("detect_scale")
           << "= " << detect_scale << " must be in [0, 8] (0 = the model's input size)";
  }
  if (FieldError e = ValidateFixedDepthRange(min_depth, max_depth); !e.empty()) return e;
  if (num_threads < 0 || num_threads > 256) {
    return InvalidField("num_threads") << "= " << num_threads << " must be in [0, 256]";
  }
  if (full && compare_full) {
    return {"compare_full", "needs RoIs to compare: it excludes depth for the whole image"};
  }
  if (decode_ahead_frames < 0 || decode_ahead_frames > 8) {
    return InvalidField("decode_ahead_frames")
           << "= " << decode_ahead_frames << " must be in [0, 8]";
  }
  if (!(follow_idle_timeout_s > 0)) {
    return InvalidField("follow_idle_timeout_s") << "= " << follow_idle_timeout_s << " must be > 0";
  }
  if (!(follow_poll_s > 0)) {
    return InvalidField("follow_poll_s") << "= " << follow_poll_s << " must be > 0";
  }
  if (follow_max_backlog < 0) {
    return InvalidField("follow_max_backlog") << "= " << follow_max_backlog << " must be >= 0";
  }
  if (city_model.empty() && !city_transform.empty()) {
    return {"city_transform", "needs a city model (the transform registers it)"};
  }
  if (!city_model.empty()) {
    if (FieldError e = change.Validate().Prefixed("change"); !e.empty()) return e;
  }
  if (!(city_model_depth_scale >= 0 && city_model_depth_scale <= 1)) {
    return InvalidField("city_model_depth_scale")
           << "= " << city_model_depth_scale << " must be in (0, 1], or 0 for depth.scale";
  }
  return ValidateDepthOptionsWithoutRange(depth).Prefixed("depth");
}

RunOptions RunOptions::Resolved() const {
  RunOptions r = *this;
  if (!r.city_model.empty() && r.city_model_depth_scale > 0) {
    r.depth.scale = r.city_model_depth_scale;
  }
  return r;
}

void to_json(json& j, const RunOptions& o) {
  j = json{{"sparse_dir", o.sparse_dir},
           {"images_dir", o.images_dir},
           {"out_dir", o.out_dir},
           {"resume", o.resume},
           {"model_path", o.model_path},
           {"rois_dir", o.rois_dir},
           {"key_every", o.key_every},
           {"score_threshold", o.score_threshold},
           {"detect_scale", o.detect_scale},
           {"detect_every", o.detect_every},
           {"new_view_share", o.new_view_share},
           {"full", o.full},
           {"compare_full", o.compare_full},
           {"mask_filter", o.mask_filter},
           {"follow", ToString(o.follow)},
           {"follow_idle_timeout_s", o.follow_idle_timeout_s},
           {"follow_poll_s", o.follow_poll_s},
           {"follow_max_backlog", o.follow_max_backlog},
           {"min_depth", o.min_depth},
           {"max_depth", o.max_depth},
           {"depth", o.depth},
           {"num_threads", o.num_threads},
           {"write_report", o.write_report},
           {"outputs", o.outputs.ToString()},
           {"city_model", o.city_model},
           {"city_transform", o.city_transform},
           {"change", o.change},
           {"city_model_depth_scale", o.city_model_depth_scale},
           {"decode_ahead_frames", o.decode_ahead_frames},
           {"background_writes", o.background_writes}};
}

void from_json(const json& j, RunOptions& o) {
  SKYSWEEP_REQUIRE(j.is_object()) << "run options must be a JSON object";
  internal::RejectUnknownKeys(j, json(RunOptions{}), "run option");
  RunOptions r;
  r.sparse_dir = Get(j, "sparse_dir", r.sparse_dir);
  r.images_dir = Get(j, "images_dir", r.images_dir);
  r.out_dir = Get(j, "out_dir", r.out_dir);
  r.resume = Get(j, "resume", r.resume);
  r.model_path = Get(j, "model_path", r.model_path);
  r.rois_dir = Get(j, "rois_dir", r.rois_dir);
  r.key_every = Get(j, "key_every", r.key_every);
  r.score_threshold = Get(j, "score_threshold", r.score_threshold);
  r.detect_scale = Get(j, "detect_scale", r.detect_scale);
  r.detect_every = Get(j, "detect_every", r.detect_every);
  r.new_view_share = Get(j, "new_view_share", r.new_view_share);
  r.full = Get(j, "full", r.full);
  r.compare_full = Get(j, "compare_full", r.compare_full);
  r.mask_filter = Get(j, "mask_filter", r.mask_filter);
  const std::string follow = Get(j, "follow", std::string(ToString(r.follow)));
  const std::optional<FollowMode> mode = FollowModeFromString(follow);
  SKYSWEEP_REQUIRE_FIELD(mode.has_value(), "follow")
      << "must be 'off', 'dir' or 'stdin', is '" << follow << "'";
  r.follow = *mode;
  r.follow_idle_timeout_s = Get(j, "follow_idle_timeout_s", r.follow_idle_timeout_s);
  r.follow_poll_s = Get(j, "follow_poll_s", r.follow_poll_s);
  r.follow_max_backlog = Get(j, "follow_max_backlog", r.follow_max_backlog);
  r.min_depth = Get(j, "min_depth", r.min_depth);
  r.max_depth = Get(j, "max_depth", r.max_depth);
  if (j.contains("depth")) depth::from_json(j.at("depth"), r.depth);
  r.num_threads = Get(j, "num_threads", r.num_threads);
  r.write_report = Get(j, "write_report", r.write_report);
  if (j.contains("outputs")) {
    ThrowIfInvalid(KeyFrameOutputs::FromString(Get(j, "outputs", std::string()), &r.outputs));
  }
  r.city_model = Get(j, "city_model", r.city_model);
  r.city_transform = Get(j, "city_transform", r.city_transform);
  if (j.contains("change")) change::from_json(j.at("change"), r.change);
  r.city_model_depth_scale = Get(j, "city_model_depth_scale", r.city_model_depth_scale);
  r.decode_ahead_frames = Get(j, "decode_ahead_frames", r.decode_ahead_frames);
  r.background_writes = Get(j, "background_writes", r.background_writes);
  o = std::move(r);
}

}  // namespace skysweep::pipeline
