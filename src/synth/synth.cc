// Synthetic data set modes: the paper's view protocol (Ruf et al., ISPRS 2018: off-nadir 0/30/60
// deg x 100..300 m, 1920x1080), continuous flights (oblique strip / low orbit) for five-image
// bundles, and detector data sets; plus the output folder writer (COLMAP, PFM, masks, COCO).
// Deviation: towns are procedural, not GoogleEarth meshes; the drone orbit uses one altitude.
#include "skysweep/synth/synth.h"

#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>

#include "random.h"
#include "skysweep/core/error.h"
#include "skysweep/core/json_checked.h"
#include "skysweep/core/logging.h"
#include "skysweep/core/timer.h"
#include "skysweep/io/depth_io.h"
#include "skysweep/io/image_io.h"
#include "skysweep/io/roi_mask.h"
#include "skysweep/io/sparse_model.h"

namespace skysweep::synth {

using ::skysweep::internal::JsonValue;
using ::skysweep::internal::RejectUnknownKeys;

namespace fs = std::filesystem;
using internal::Rng;

namespace {
constexpr double kDeg = M_PI / 180.0;

FieldError SizeError(int w, int h) {
  for (const auto& [name, side] : {std::pair{"width", w}, std::pair{"height", h}}) {
    if (side < 16 || side > 8192)
      return InvalidField(name) << "= " << side << " must be in [16, 8192]";
  }
  return {};
}
FieldError FovError(double hfov) {
  if (!(hfov > 5 && hfov < 150))
    return InvalidField("hfov_deg") << "= " << hfov << " must be in (5, 150)";
  return {};
}
FieldError FirstError(std::initializer_list<FieldError> errors) {
  for (const FieldError& e : errors)
    if (!e.empty()) return e;
  return {};
}

std::string FrameName(int k) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%06d", k);
  return buf;
}
}  // namespace

// ---------------------------------------------------------------------------------------------
// Cameras

Camera MakeCamera(int width, int height, double hfov_deg, const Vector3d& centre,
                  const Vector3d& viewing_direction, const Vector3d& right_hint) {
  const Vector3d z = viewing_direction.normalized();
  Vector3d x = right_hint - right_hint.dot(z) * z;
  SKYSWEEP_REQUIRE(x.norm() > 1e-9) << "camera right_hint is parallel to the viewing direction";
  x.normalize();
  const Vector3d y = z.cross(x);
  Matrix3d R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = z;
  const double f = 0.5 * width / std::tan(0.5 * hfov_deg * kDeg);
  Matrix3d K = Matrix3d::Identity();
  K(0, 0) = K(1, 1) = f;
  K(0, 2) = 0.5 * width;
  K(1, 2) = 0.5 * height;
  return Camera(K, R, centre, width, height);
}

Camera LookAtCamera(int width, int height, double hfov_deg, const Vector3d& target,
                    double distance_m, double off_nadir_deg, double azimuth_deg) {
  const double az = azimuth_deg * kDeg, th = off_nadir_deg * kDeg;
  const Vector3d h(std::sin(az), std::cos(az), 0);
  const Vector3d f = std::sin(th) * h + std::cos(th) * Vector3d(0, 0, -1);
  const Vector3d right = h.cross(Vector3d(0, 0, 1));
  return MakeCamera(width, height, hfov_deg, target - distance_m * f, f, right);
}

// ---------------------------------------------------------------------------------------------
// Options

FieldError FrameFileFormat::Validate() const {
  if (jpeg_quality < 1 || jpeg_quality > 100) {
    return InvalidField("jpeg_quality") << "= " << jpeg_quality << " must be in [1, 100]";
  }
  return {};
}

FieldError FlightOptions::Validate() const {
  if (frames < 1 || frames > 100000) {
    return InvalidField("frames") << "= " << frames << " must be in [1, 100000]";
  }
  if (!(altitude_m > 2 && altitude_m <= 5000)) {
    return InvalidField("altitude_m") << "= " << altitude_m << " must be in (2, 5000]";
  }
  if (!(off_nadir_deg >= 0 && off_nadir_deg <= 80)) {
    return InvalidField("off_nadir_deg") << "= " << off_nadir_deg << " must be in [0, 80]";
  }
  if (!(speed_m_per_frame > 0 && speed_m_per_frame < 1000)) {
    return InvalidField("speed_m_per_frame")
           << "= " << speed_m_per_frame << " must be in (0, 1000)";
  }
  if (!(orbit_radius_m > 0 && orbit_radius_m < 5000)) {
    return InvalidField("orbit_radius_m") << "= " << orbit_radius_m << " must be in (0, 5000)";
  }
  if (!std::isfinite(heading_deg)) return {"heading_deg", "must be finite"};
  if (!std::isfinite(look_offset_deg)) return {"look_offset_deg", "must be finite"};
  return FirstError({SizeError(width, height), FovError(hfov_deg),
                     format.Validate().Prefixed("format"), town.Validate().Prefixed("town"),
                     render.Validate().Prefixed("render"), rules.Validate().Prefixed("rules"),
                     changes_seed != 0 ? changes.Validate().Prefixed("changes") : FieldError{}});
}

FieldError ViewsOptions::Validate() const {
  if (scenes < 1 || scenes > 10000) {
    return InvalidField("scenes") << "= " << scenes << " must be in [1, 10000]";
  }
  if (off_nadir_deg.empty()) return {"off_nadir_deg", "must name at least one angle"};
  if (distance_m.empty()) return {"distance_m", "must name at least one distance"};
  for (double a : off_nadir_deg) {
    if (!(a >= 0 && a <= 80))
      return InvalidField("off_nadir_deg") << "values must be in [0, 80], got " << a;
  }
  for (double d : distance_m) {
    if (!(d > 1 && d <= 5000))
      return InvalidField("distance_m") << "values must be in (1, 5000], got " << d;
  }
  return FirstError({SizeError(width, height), FovError(hfov_deg), town.Validate().Prefixed("town"),
                     render.Validate().Prefixed("render"), rules.Validate().Prefixed("rules")});
}

FieldError DatasetOptions::Validate() const {
  if (train < 0) return InvalidField("train") << "= " << train << " must be >= 0";
  if (val < 0) return InvalidField("val") << "= " << val << " must be >= 0";
  if (train + val < 1) return {"train", "= 0 needs val >= 1 (a data set of at least one image)"};
  if (images_per_scene < 1) {
    return InvalidField("images_per_scene") << "= " << images_per_scene << " must be >= 1";
  }
  if (!(min_distance_m > 1 && min_distance_m <= 5000)) {
    return InvalidField("min_distance_m") << "= " << min_distance_m << " must be in (1, 5000]";
  }
  if (!(max_distance_m >= min_distance_m && max_distance_m <= 5000)) {
    return InvalidField("max_distance_m") << "= " << max_distance_m << " must be in ["
                                          << min_distance_m << ", 5000] (not below min_distance_m)";
  }
  if (!(max_off_nadir_deg >= 0 && max_off_nadir_deg <= 80)) {
    return InvalidField("max_off_nadir_deg") << "= " << max_off_nadir_deg << " must be in [0, 80]";
  }
  if (!(min_hfov_deg > 5 && min_hfov_deg < 150)) {
    return InvalidField("min_hfov_deg") << "= " << min_hfov_deg << " must be in (5, 150)";
  }
  if (!(max_hfov_deg >= min_hfov_deg && max_hfov_deg < 150)) {
    return InvalidField("max_hfov_deg") << "= " << max_hfov_deg << " must be in [" << min_hfov_deg
                                        << ", 150) (not below min_hfov_deg)";
  }
  return FirstError({SizeError(width, height), town.Validate().Prefixed("town"),
                     render.Validate().Prefixed("render"), rules.Validate().Prefixed("rules")});
}

void to_json(nlohmann::json& j, const FlightOptions& o) {
  j = nlohmann::json{{"frames", o.frames},
                     {"width", o.width},
                     {"height", o.height},
                     {"hfov_deg", o.hfov_deg},
                     {"altitude_m", o.altitude_m},
                     {"off_nadir_deg", o.off_nadir_deg},
                     {"speed_m_per_frame", o.speed_m_per_frame},
                     {"heading_deg", o.heading_deg},
                     {"look_offset_deg", o.look_offset_deg},
                     {"orbit", o.orbit},
                     {"orbit_radius_m", o.orbit_radius_m},
                     {"previews", o.previews},
                     {"format", {{"jpeg", o.format.jpeg}, {"jpeg_quality", o.format.jpeg_quality}}},
                     {"town", o.town},
                     {"render", o.render},
                     {"rules", o.rules},
                     {"changes_seed", o.changes_seed},
                     {"changes", o.changes}};
}
void from_json(const nlohmann::json& j, FlightOptions& o) {
  FlightOptions d;
  RejectUnknownKeys(j, nlohmann::json(d), "flight option");
  o.frames = JsonValue(j, "frames", d.frames);
  o.width = JsonValue(j, "width", d.width);
  o.height = JsonValue(j, "height", d.height);
  o.hfov_deg = JsonValue(j, "hfov_deg", d.hfov_deg);
  o.altitude_m = JsonValue(j, "altitude_m", d.altitude_m);
  o.off_nadir_deg = JsonValue(j, "off_nadir_deg", d.off_nadir_deg);
  o.speed_m_per_frame = JsonValue(j, "speed_m_per_frame", d.speed_m_per_frame);
  o.heading_deg = JsonValue(j, "heading_deg", d.heading_deg);
  o.look_offset_deg = JsonValue(j, "look_offset_deg", d.look_offset_deg);
  o.orbit = JsonValue(j, "orbit", d.orbit);
  o.orbit_radius_m = JsonValue(j, "orbit_radius_m", d.orbit_radius_m);
  o.previews = JsonValue(j, "previews", d.previews);
  if (j.contains("format")) {
    o.format.jpeg = JsonValue(j.at("format"), "jpeg", d.format.jpeg);
    o.format.jpeg_quality = JsonValue(j.at("format"), "jpeg_quality", d.format.jpeg_quality);
  }
  if (j.contains("town")) o.town = j.at("town").get<TownOptions>();
  if (j.contains("render")) o.render = j.at("render").get<RenderOptions>();
  if (j.contains("rules")) o.rules = j.at("rules").get<AnnotationRules>();
  o.changes_seed = JsonValue(j, "changes_seed", d.changes_seed);
  if (j.contains("changes")) o.changes = j.at("changes").get<TownChangeOptions>();
}
void to_json(nlohmann::json& j, const ViewsOptions& o) {
  j = nlohmann::json{{"scenes", o.scenes},
                     {"width", o.width},
                     {"height", o.height},
                     {"hfov_deg", o.hfov_deg},
                     {"off_nadir_deg", o.off_nadir_deg},
                     {"distance_m", o.distance_m},
                     {"previews", o.previews},
                     {"town", o.town},
                     {"render", o.render},
                     {"rules", o.rules}};
}
void from_json(const nlohmann::json& j, ViewsOptions& o) {
  ViewsOptions d;
  RejectUnknownKeys(j, nlohmann::json(d), "views option");
  o.scenes = JsonValue(j, "scenes", d.scenes);
  o.width = JsonValue(j, "width", d.width);
  o.height = JsonValue(j, "height", d.height);
  o.hfov_deg = JsonValue(j, "hfov_deg", d.hfov_deg);
  o.off_nadir_deg = JsonValue(j, "off_nadir_deg", d.off_nadir_deg);
  o.distance_m = JsonValue(j, "distance_m", d.distance_m);
  o.previews = JsonValue(j, "previews", d.previews);
  if (j.contains("town")) o.town = j.at("town").get<TownOptions>();
  if (j.contains("render")) o.render = j.at("render").get<RenderOptions>();
  if (j.contains("rules")) o.rules = j.at("rules").get<AnnotationRules>();
}
void to_json(nlohmann::json& j, const DatasetOptions& o) {
  j = nlohmann::json{{"train", o.train},
                     {"val", o.val},
                     {"width", o.width},
                     {"height", o.height},
                     {"images_per_scene", o.images_per_scene},
                     {"min_distance_m", o.min_distance_m},
                     {"max_distance_m", o.max_distance_m},
                     {"max_off_nadir_deg", o.max_off_nadir_deg},
                     {"min_hfov_deg", o.min_hfov_deg},
                     {"max_hfov_deg", o.max_hfov_deg},
                     {"sensor_effects", o.sensor_effects},
                     {"vary_sun", o.vary_sun},
                     {"previews", o.previews},
                     {"town", o.town},
                     {"render", o.render},
                     {"rules", o.rules}};
}
void from_json(const nlohmann::json& j, DatasetOptions& o) {
  DatasetOptions d;
  RejectUnknownKeys(j, nlohmann::json(d), "dataset option");
  o.train = JsonValue(j, "train", d.train);
  o.val = JsonValue(j, "val", d.val);
  o.width = JsonValue(j, "width", d.width);
  o.height = JsonValue(j, "height", d.height);
  o.images_per_scene = JsonValue(j, "images_per_scene", d.images_per_scene);
  o.min_distance_m = JsonValue(j, "min_distance_m", d.min_distance_m);
  o.max_distance_m = JsonValue(j, "max_distance_m", d.max_distance_m);
  o.max_off_nadir_deg = JsonValue(j, "max_off_nadir_deg", d.max_off_nadir_deg);
  o.min_hfov_deg = JsonValue(j, "min_hfov_deg", d.min_hfov_deg);
  o.max_hfov_deg = JsonValue(j, "max_hfov_deg", d.max_hfov_deg);
  o.sensor_effects = JsonValue(j, "sensor_effects", d.sensor_effects);
  o.vary_sun = JsonValue(j, "vary_sun", d.vary_sun);
  o.previews = JsonValue(j, "previews", d.previews);
  if (j.contains("town")) o.town = j.at("town").get<TownOptions>();
  if (j.contains("render")) o.render = j.at("render").get<RenderOptions>();
  if (j.contains("rules")) o.rules = j.at("rules").get<AnnotationRules>();
}

// ---------------------------------------------------------------------------------------------
// Flights

namespace {
// The building whose footprint centre is nearest to (x, y); nullptr for an empty town.
const Building* NearestBuilding(const Town& town, double x, double y) {
  const Building* best = nullptr;
  double bd = 1e300;
  for (const Building& b : town.buildings) {
    const double cx = 0.5 * (b.bounds_min.x() + b.bounds_max.x()),
                 cy = 0.5 * (b.bounds_min.y() + b.bounds_max.y());
    const double d = std::hypot(cx - x, cy - y);
    if (d < bd) {
      bd = d;
      best = &b;
    }
  }
  return best;
}
}  // namespace

std::vector<Camera> FlightCameras(const Town& town, const FlightOptions& o) {
  ThrowIfInvalid(o.Validate());
  std::vector<Camera> cams;
  cams.reserve(o.frames);
  const double mid = 0.5 * (o.frames - 1);
  if (o.orbit) {
    const Building* b = NearestBuilding(town, 0, 0);
    Vector3d target(0, 0, 5);
    if (b != nullptr) {
      target = 0.5 * (b->bounds_min + b->bounds_max);
      target.z() = 0.5 * b->top_height_m;
    }
    const double step = o.speed_m_per_frame / o.orbit_radius_m;  // radians per frame
    const double phi0 = o.heading_deg * kDeg;
    for (int k = 0; k < o.frames; ++k) {
      const double phi = phi0 + (k - mid) * step;
      const Vector3d c(target.x() + o.orbit_radius_m * std::sin(phi),
                       target.y() + o.orbit_radius_m * std::cos(phi), o.altitude_m);
      const Vector3d f = (target - c).normalized();
      Vector3d right = f.cross(Vector3d(0, 0, 1));
      if (right.norm() < 1e-9) right = Vector3d(std::cos(phi), -std::sin(phi), 0);
      cams.push_back(MakeCamera(o.width, o.height, o.hfov_deg, c, f, right));
    }
    return cams;
  }
  const double hd = o.heading_deg * kDeg, la = (o.heading_deg + o.look_offset_deg) * kDeg;
  const double th = o.off_nadir_deg * kDeg;
  const Vector3d h(std::sin(hd), std::cos(hd), 0);
  const Vector3d look(std::sin(la), std::cos(la), 0);
  const Vector3d f = std::sin(th) * look + std::cos(th) * Vector3d(0, 0, -1);
  const Vector3d right = look.cross(Vector3d(0, 0, 1));
  // The middle frame looks at the town centre.
  const Vector3d c_mid = Vector3d(0, 0, o.altitude_m) - o.altitude_m * std::tan(th) * look;
  for (int k = 0; k < o.frames; ++k)
    cams.push_back(MakeCamera(o.width, o.height, o.hfov_deg,
                              c_mid + (k - mid) * o.speed_m_per_frame * h, f, right));
  return cams;
}

std::vector<RenderedFrame> RenderFlight(const FlightOptions& options, std::uint64_t seed) {
  const Town town = GenerateTown(options.town, seed);
  const std::vector<Camera> cams = FlightCameras(town, options);
  const auto renderer = Renderer::Create(town, options.render);
  std::vector<RenderedFrame> frames;
  frames.reserve(cams.size());
  for (std::size_t k = 0; k < cams.size(); ++k) {
    frames.push_back(renderer->Render(cams[k], options.rules));
    frames.back().name = FrameName(static_cast<int>(k)) + ".png";
  }
  return frames;
}

// ---------------------------------------------------------------------------------------------
// Output folder

struct SynthFolderWriter::State {
  std::string out_dir, tmp_dir;
  bool finished = false;
  bool previews = false;
  FrameFileFormat format;
  std::vector<Camera> cameras;
  std::vector<std::vector<BuildingBox>> boxes;
  std::vector<std::vector<std::vector<Polygon>>> outlines;  // per frame, per box
  std::vector<std::pair<int, int>> sizes;
  // Sparse "SfM" points: per frame, ground-truth surface points sampled on a grid, and a coarse
  // depth map (every kCoarseStep-th pixel) to decide in which other frames a point is visible.
  std::vector<std::vector<Eigen::Vector3d>> sampled_points;
  std::vector<ImageF32> coarse_depth;

  // Finish()'s steps. The frames' cameras with the sampled points and their tracks.
  SparseModel TrackedSparseModel(const SceneInfo& info) const;
  // annotations.json: the COCO images and annotations (box and outline) of every frame.
  nlohmann::json CocoAnnotations(const SceneInfo& info) const;
  // Renames tmp_dir to out_dir; an existing out_dir is moved aside and removed only after.
  void SwapIntoPlace() const;
};

namespace {
constexpr int kPointStep = 24;  // grid step (px) of the sampled sparse points
// At most this many sampled points per frame (as SfM gives a few thousand per image at any
// resolution): larger frames use a coarser grid, so a 12 MP model stays tens of MB.
constexpr long long kMaxPointsPerFrame = 5000;

// The grid step of the sampled sparse points of a width x height frame.
int PointStep(int width, int height) {
  const double per_point = static_cast<double>(width) * height / kMaxPointsPerFrame;
  return std::max(kPointStep, static_cast<int>(std::ceil(std::sqrt(per_point))));
}
constexpr int kCoarseStep = 4;           // subsampling of the visibility depth maps
constexpr double kVisibleRelTol = 0.01;  // |z - z_gt| <= 1 % of z: the point is visible
constexpr int kTrackFrames = 10;         // frames searched on either side for observations

// Observations of `X` in the frames [first, last) whose coarse depth agrees with its depth.
void AddTrack(const Eigen::Vector3d& X, std::int64_t id, int first, int last,
              const std::vector<Camera>& cameras, const std::vector<ImageF32>& coarse,
              SparseModel* model) {
  ColmapPoint3D p;
  p.id = id;
  p.xyz = X;
  p.rgb[0] = p.rgb[1] = p.rgb[2] = 128;
  for (int k = first; k < last; ++k) {
    const Camera& cam = cameras[k];
    const auto px = cam.Project(X);
    if (!px || !cam.InImage(*px)) continue;
    const ImageF32& d = coarse[k];
    const int cx = std::min(d.width() - 1, static_cast<int>(px->x()) / kCoarseStep);
    const int cy = std::min(d.height() - 1, static_cast<int>(px->y()) / kCoarseStep);
    const double z = cam.WorldToCamera(X).z();
    const float gt = d(cx, cy);
    if (!(gt > 0) || std::abs(gt - z) > kVisibleRelTol * z) continue;
    ColmapImage& img = model->images.at(k + 1);  // AddImage numbers images 1, 2, ...
    ColmapPoint2D obs;
    obs.xy = *px;
    obs.point3d_id = id;
    p.track.emplace_back(img.id, static_cast<int>(img.points2d.size()));
    img.points2d.push_back(obs);
  }
  if (!p.track.empty()) model->points3d.emplace(id, std::move(p));
}
}  // namespace

Bundle FrameBundle(const std::vector<RenderedFrame>& frames, int reference) {
  SKYSWEEP_CHECK(reference >= 2 && reference + 2 < static_cast<int>(frames.size()))
      << "FrameBundle: reference " << reference << " of " << frames.size() << " frames";
  auto view = [](const RenderedFrame& f) {
    BundleView v;
    v.name = f.name;
    v.camera = f.camera;
    v.image = f.image.view();
    return v;
  };
  Bundle b;
  b.reference = view(frames[reference]);
  b.matching = {view(frames[reference - 2]), view(frames[reference - 1]),
                view(frames[reference + 1]), view(frames[reference + 2])};
  return b;
}

namespace {

// Each box's visible mask pixels as polygons (roi_mask.h: vertices a quarter pixel inside the
// pixel edges, simplified to half a pixel), in image coordinates.
std::vector<std::vector<Polygon>> BoxOutlines(const RenderedFrame& frame) {
  std::vector<std::vector<Polygon>> out;
  for (const BuildingBox& b : frame.boxes) {
    ImageU8 mask(b.x1 - b.x0, b.y1 - b.y0, 1);
    for (int y = b.y0; y < b.y1; ++y) {
      const std::uint16_t* row = frame.instance_mask.Row(y);
      for (int x = b.x0; x < b.x1; ++x) mask(x - b.x0, y - b.y0) = row[x] == b.instance;
    }
    out.push_back(TraceOutline(
        mask.view(), MaskGrid{static_cast<double>(b.x0), static_cast<double>(b.y0)}, 0.5));
  }
  return out;
}

// COCO polygons: [[x0, y0, x1, y1, ...], ...], rounded to 1/100 px.
nlohmann::json CocoSegmentation(const std::vector<Polygon>& outline) {
  nlohmann::json polygons = nlohmann::json::array();
  for (const Polygon& p : outline) {
    nlohmann::json flat = nlohmann::json::array();
    for (const auto& v : p) {
      flat.push_back(std::round(v[0] * 100) / 100);
      flat.push_back(std::round(v[1] * 100) / 100);
    }
    polygons.push_back(std::move(flat));
  }
  return polygons;
}

// scene.json: generator, mode, seeds, frame count, frame scenes and options.
nlohmann::json SceneJson(const SceneInfo& info, int num_frames) {
  nlohmann::json scene;
  scene["generator"] = "skysweep synth";
  scene["mode"] = info.mode;
  scene["seeds"] = info.seeds;
  scene["frames"] = num_frames;
  if (!info.frame_scene.empty()) scene["frame_scene"] = info.frame_scene;
  scene["options"] = info.options_json.empty() ? nlohmann::json::object()
                                               : nlohmann::json::parse(info.options_json);
  return scene;
}

}  // namespace

SparseModel SynthFolderWriter::State::TrackedSparseModel(const SceneInfo& info) const {
  const int num_frames = static_cast<int>(cameras.size());
  SparseModel model;
  for (int k = 0; k < num_frames; ++k)
    model.AddImage(FrameName(k) + format.Extension(), cameras[k]);
  // Sparse points with tracks, as structure from motion would give them (the depth range of
  // `skysweep run` / `depth` comes from them). Tracks stay within the frame's own scene.
  std::int64_t next_id = 1;
  for (int k = 0; k < num_frames; ++k) {
    const int scene = info.frame_scene.empty() ? 0 : info.frame_scene[k];
    int first = k, last = k + 1;
    while (first > 0 && (info.frame_scene.empty() ? 0 : info.frame_scene[first - 1]) == scene)
      --first;
    while (last < num_frames && (info.frame_scene.empty() ? 0 : info.frame_scene[last]) == scene)
      ++last;
    // Long flights: a point is looked for in the neighbouring frames only (bundles span +-2).
    first = std::max(first, k - kTrackFrames);
    last = std::min(last, k + kTrackFrames + 1);
    for (const Eigen::Vector3d& X : sampled_points[k]) {
      AddTrack(X, next_id++, first, last, cameras, coarse_depth, &model);
    }
  }
  return model;
}

nlohmann::json SynthFolderWriter::State::CocoAnnotations(const SceneInfo& info) const {
  const int num_frames = static_cast<int>(cameras.size());
  nlohmann::json coco;
  coco["info"] = {{"description", "skysweep synthetic oblique aerial images (" + info.mode + ")"},
                  {"version", "1"}};
  coco["categories"] =
      nlohmann::json::array({{{"id", 1}, {"name", "building"}, {"supercategory", "structure"}}});
  nlohmann::json images = nlohmann::json::array(), anns = nlohmann::json::array();
  long long ann_id = 1;
  for (int k = 0; k < num_frames; ++k) {
    const int image_id = k + 1;
    images.push_back({{"id", image_id},
                      {"file_name", FrameName(k) + format.Extension()},
                      {"width", sizes[k].first},
                      {"height", sizes[k].second}});
    for (std::size_t i = 0; i < boxes[k].size(); ++i) {
      const BuildingBox& b = boxes[k][i];
      anns.push_back({{"id", ann_id++},
                      {"image_id", image_id},
                      {"category_id", 1},
                      {"bbox", {b.x0, b.y0, b.x1 - b.x0, b.y1 - b.y0}},
                      {"area", b.visible_pixels},
                      {"segmentation", CocoSegmentation(outlines[k][i])},
                      {"iscrowd", b.ignore ? 1 : 0},
                      {"ignore", b.ignore ? 1 : 0},
                      {"instance_id", b.instance},
                      {"visible_fraction", std::round(b.visible_fraction * 1e4) / 1e4},
                      {"in_image_fraction", std::round(b.in_image_fraction * 1e4) / 1e4},
                      {"truncated", b.truncated}});
    }
  }
  coco["images"] = std::move(images);
  coco["annotations"] = std::move(anns);
  return coco;
}

void SynthFolderWriter::State::SwapIntoPlace() const {
  std::error_code ec;
  const std::string old = out_dir + ".old-" + std::to_string(::getpid());
  const bool had_old = fs::exists(out_dir);
  if (had_old) {
    fs::rename(out_dir, old, ec);
    SKYSWEEP_REQUIRE(!ec) << out_dir << ": cannot move the existing folder aside: " << ec.message();
  }
  fs::rename(tmp_dir, out_dir, ec);
  SKYSWEEP_REQUIRE(!ec) << out_dir << ": cannot rename " << tmp_dir << ": " << ec.message();
  if (had_old) fs::remove_all(old, ec);
}

SynthFolderWriter::SynthFolderWriter(const std::string& out_dir, bool previews,
                                     FrameFileFormat format)
    : state_(std::make_unique<State>()) {
  state_->previews = previews;
  state_->format = format;
  SKYSWEEP_REQUIRE_FIELD(!out_dir.empty(), "out_dir") << "must name a folder";
  fs::path out = fs::path(out_dir).lexically_normal();
  if (out.filename().empty()) out = out.parent_path();
  state_->out_dir = out.string();
  state_->tmp_dir = state_->out_dir + ".tmp-" + std::to_string(::getpid());
  std::error_code ec;
  fs::remove_all(state_->tmp_dir, ec);
  for (const char* sub : {"images", "depth", "masks", "sparse"})
    EnsureDirectory(state_->tmp_dir + "/" + sub);
  if (previews) EnsureDirectory(state_->tmp_dir + "/previews");
}

SynthFolderWriter::~SynthFolderWriter() {
  if (state_ && !state_->finished) {
    std::error_code ec;
    fs::remove_all(state_->tmp_dir, ec);
  }
}

const std::string& SynthFolderWriter::staging_dir() const { return state_->tmp_dir; }

int SynthFolderWriter::num_frames() const { return static_cast<int>(state_->cameras.size()); }

void SynthFolderWriter::Add(const RenderedFrame& frame) {
  SKYSWEEP_CHECK(!state_->finished) << "Add() after Finish()";
  const std::string name = FrameName(num_frames());
  const std::string& t = state_->tmp_dir;
  ImageWriteOptions image_options;
  image_options.jpeg_quality = state_->format.jpeg_quality;
  WriteImage(t + "/images/" + name + state_->format.Extension(), frame.image, image_options);
  WritePfm(t + "/depth/" + name + ".pfm", frame.depth);
  WriteImage16(t + "/masks/" + name + ".png", frame.instance_mask);
  if (state_->previews) {
    WriteColorizedDepth(t + "/previews/" + name + "_depth.png", frame.depth);
    WriteImage(t + "/previews/" + name + "_boxes.png", BoxOverlay(frame));
  }
  state_->cameras.push_back(frame.camera);
  state_->boxes.push_back(frame.boxes);
  state_->outlines.push_back(BoxOutlines(frame));
  state_->sizes.emplace_back(frame.image.width(), frame.image.height());
  std::vector<Eigen::Vector3d> points;
  const int step = PointStep(frame.depth.width(), frame.depth.height());
  for (int y = step / 2; y < frame.depth.height(); y += step) {
    for (int x = step / 2; x < frame.depth.width(); x += step) {
      const float z = frame.depth(x, y);
      if (z > 0) points.push_back(frame.camera.BackProject(Vector2d(x + 0.5, y + 0.5), z));
    }
  }
  state_->sampled_points.push_back(std::move(points));
  ImageF32 coarse((frame.depth.width() + kCoarseStep - 1) / kCoarseStep,
                  (frame.depth.height() + kCoarseStep - 1) / kCoarseStep);
  for (int y = 0; y < coarse.height(); ++y)
    for (int x = 0; x < coarse.width(); ++x)
      coarse(x, y) = frame.depth(x * kCoarseStep, y * kCoarseStep);
  state_->coarse_depth.push_back(std::move(coarse));
}

void SynthFolderWriter::Finish(const SceneInfo& info) {
  SKYSWEEP_CHECK(!state_->finished) << "Finish() twice";
  State& s = *state_;
  WriteSparseModelText(s.TrackedSparseModel(info), s.tmp_dir + "/sparse");
  WriteBytesAtomically(s.tmp_dir + "/annotations.json", s.CocoAnnotations(info).dump(1) + "\n");
  WriteBytesAtomically(s.tmp_dir + "/scene.json", SceneJson(info, num_frames()).dump(2) + "\n");
  // Swap into place: the old folder (if any) is removed only after the new one is complete.
  s.SwapIntoPlace();
  s.finished = true;
}

ImageU8 BoxOverlay(const RenderedFrame& frame) {
  ImageU8 out = frame.image;
  const int W = out.width(), H = out.height();
  SKYSWEEP_REQUIRE(frame.instance_mask.width() == W && frame.instance_mask.height() == H &&
                   out.channels() == 3)
      << "BoxOverlay: image and mask sizes differ";
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const int id = frame.instance_mask(x, y);
      if (id == 0) continue;
      const std::uint32_t h = internal::Hash32(static_cast<std::uint32_t>(id) * 2654435761u);
      for (int c = 0; c < 3; ++c) {
        const int tint = static_cast<int>((h >> (8 * c)) & 0xff);
        out(x, y, c) = static_cast<std::uint8_t>((out(x, y, c) * 3 + tint) / 4);
      }
    }
  const int t = std::max(1, std::min(W, H) / 360);
  for (const BuildingBox& b : frame.boxes) {
    const std::uint8_t col[3] = {static_cast<std::uint8_t>(b.ignore ? 255 : 40), 255,
                                 static_cast<std::uint8_t>(b.ignore ? 0 : 40)};
    for (int y = b.y0; y < b.y1; ++y)
      for (int x = b.x0; x < b.x1; ++x) {
        const bool edge = x < b.x0 + t || x >= b.x1 - t || y < b.y0 + t || y >= b.y1 - t;
        if (!edge) continue;
        for (int c = 0; c < 3; ++c) out(x, y, c) = col[c];
      }
  }
  return out;
}

void WriteSynthFolder(const std::vector<RenderedFrame>& frames, const SceneInfo& info,
                      const std::string& out_dir) {
  SynthFolderWriter writer(out_dir);
  for (const RenderedFrame& f : frames) writer.Add(f);
  writer.Finish(info);
}

// ---------------------------------------------------------------------------------------------
// Run entry points

namespace {

// The city model of the original town and the ground truth of the edit, into dir.
void WriteChangeFiles(const Town& original, const FlightOptions& o, TownEdit* edit,
                      const std::vector<std::vector<BuildingBox>>& boxes,
                      const std::vector<Camera>& cams, const std::string& dir) {
  EnsureDirectory(dir);
  WriteCityModelObj(original, o.changes, dir + "/city.obj");
  WriteCityModelCityGml(original, o.changes, dir + "/city.gml");
  WriteTownTransform(o.changes, o.changes_seed, dir + "/transform.json");
  // Frames that see each building: >= min_visible_pixels of its mask (demolished ones: its
  // original roof centre inside the image).
  for (BuildingChangeTruth& t : edit->truth) {
    for (std::size_t k = 0; k < boxes.size(); ++k) {
      const std::string frame = FrameName(static_cast<int>(k)) + o.format.Extension();
      if (t.instance == 0) {
        const Building& b = original.buildings[std::stoi(t.id.substr(1)) - 1];
        Vector3d top = 0.5 * (b.bounds_min + b.bounds_max);
        top.z() = b.top_height_m;
        const auto p = cams[k].Project(top);
        if (p && cams[k].InImage(*p)) t.frames.push_back(frame);
        continue;
      }
      for (const BuildingBox& box : boxes[k])
        if (box.instance == t.instance && box.visible_pixels >= o.rules.min_visible_pixels)
          t.frames.push_back(frame);
    }
  }
  WriteChangeTruth(edit->truth, dir + "/changes_gt.json");
}

}  // namespace

void RunSynthFlight(const FlightOptions& options, std::uint64_t seed, const std::string& out_dir) {
  ThrowIfInvalid(options.Validate());
  Timer timer;
  const Town town = GenerateTown(options.town, seed);
  const std::vector<Camera> cams = FlightCameras(town, options);
  // Two epochs: the flight sees the edited town; the model is the original one.
  std::optional<TownEdit> edit;
  if (options.changes_seed != 0) edit = EditTown(town, cams, options.changes, options.changes_seed);
  const Town& seen = edit ? edit->edited : town;
  const auto renderer = Renderer::Create(seen, options.render);
  SynthFolderWriter writer(out_dir, options.previews, options.format);
  std::vector<std::vector<BuildingBox>> boxes;
  for (std::size_t k = 0; k < cams.size(); ++k) {
    const RenderedFrame frame = renderer->Render(cams[k], options.rules);
    writer.Add(frame);
    if (edit) boxes.push_back(frame.boxes);
    SKYSWEEP_LOG(kInfo) << "synth flight: frame " << k + 1 << "/" << cams.size();
  }
  if (edit)
    WriteChangeFiles(town, options, &*edit, boxes, cams, writer.staging_dir() + "/city_model");
  SceneInfo info;
  info.mode = "flight";
  info.seeds = {seed};
  info.options_json = nlohmann::json(options).dump();
  writer.Finish(info);
  SKYSWEEP_LOG(kInfo) << "synth flight: " << cams.size() << " frames, " << seen.buildings.size()
                      << " buildings, " << seen.triangles.size() << " triangles -> " << out_dir
                      << " in " << timer.ElapsedSeconds() << " s";
}

void RunSynthViews(const ViewsOptions& options, std::uint64_t seed, const std::string& out_dir) {
  ThrowIfInvalid(options.Validate());
  Timer timer;
  SynthFolderWriter writer(out_dir, options.previews);
  SceneInfo info;
  info.mode = "views";
  for (int s = 0; s < options.scenes; ++s) {
    const std::uint64_t scene_seed = seed + static_cast<std::uint64_t>(s);
    info.seeds.push_back(scene_seed);
    const Town town = GenerateTown(options.town, scene_seed);
    const auto renderer = Renderer::Create(town, options.render);
    Rng rng(scene_seed ^ 0x7669657773ULL);
    const double azimuth = rng.Uniform(0, 360);
    // Target: the building nearest the town centre at ground level (the scene's subject).
    const Building* b = NearestBuilding(town, 0, 0);
    Vector3d target(0, 0, 0);
    if (b != nullptr)
      target = Vector3d(0.5 * (b->bounds_min.x() + b->bounds_max.x()),
                        0.5 * (b->bounds_min.y() + b->bounds_max.y()), 0);
    for (double off : options.off_nadir_deg) {
      for (double dist : options.distance_m) {
        const Camera cam = LookAtCamera(options.width, options.height, options.hfov_deg, target,
                                        dist, off, azimuth);
        writer.Add(renderer->Render(cam, options.rules));
        info.frame_scene.push_back(s);
      }
    }
    SKYSWEEP_LOG(kInfo) << "synth views: scene " << s + 1 << "/" << options.scenes << " done";
  }
  info.options_json = nlohmann::json(options).dump();
  writer.Finish(info);
  SKYSWEEP_LOG(kInfo) << "synth views: " << writer.num_frames() << " images -> " << out_dir
                      << " in " << timer.ElapsedSeconds() << " s";
}

namespace {

void DatasetSplit(const DatasetOptions& o, const std::vector<std::uint64_t>& scene_seeds, int count,
                  const std::string& mode, const std::string& dir) {
  SynthFolderWriter writer(dir, o.previews);
  SceneInfo info;
  info.mode = mode;
  int done = 0;
  for (std::size_t s = 0; s < scene_seeds.size() && done < count; ++s) {
    const std::uint64_t seed = scene_seeds[s];
    info.seeds.push_back(seed);
    Rng rng(seed ^ 0x64617461ULL);
    TownOptions town = o.town;
    town.density = std::clamp(town.density + rng.Uniform(-0.25, 0.2), 0.2, 1.0);
    town.vegetation = std::clamp(town.vegetation + rng.Uniform(-0.2, 0.25), 0.0, 1.0);
    town.max_storeys = std::clamp(
        rng.UniformInt(town.min_storeys, std::max(town.min_storeys, town.max_storeys) + 4),
        town.min_storeys, 20);
    RenderOptions render = o.render;
    if (o.vary_sun) {
      render.sun_azimuth_deg = rng.Uniform(0, 359.9);
      render.sun_elevation_deg = rng.Uniform(25, 70);
      render.sun_intensity = o.render.sun_intensity * rng.Uniform(0.7, 1.2);
      render.sky_intensity = o.render.sky_intensity * rng.Uniform(0.8, 1.3);
    }
    const Town t = GenerateTown(town, seed);
    const auto renderer = Renderer::Create(t, render);
    const Rect2& area = t.ground.town;
    for (int i = 0; i < o.images_per_scene && done < count; ++i, ++done) {
      Vector3d target(rng.Uniform(area.x0, area.x1) * 0.8, rng.Uniform(area.y0, area.y1) * 0.8, 0);
      const double dist = rng.Uniform(o.min_distance_m, o.max_distance_m);
      const double off = rng.Uniform(0, o.max_off_nadir_deg);
      const double az = rng.Uniform(0, 360);
      const double fov = rng.Uniform(o.min_hfov_deg, o.max_hfov_deg);
      SensorOptions sensor = render.sensor;
      if (o.sensor_effects) {
        sensor.exposure = std::clamp(sensor.exposure * rng.Uniform(0.75, 1.3), 0.05, 8.0);
        sensor.white_balance_r =
            std::clamp(sensor.white_balance_r * rng.Uniform(0.88, 1.12), 0.1, 4.0);
        sensor.white_balance_b =
            std::clamp(sensor.white_balance_b * rng.Uniform(0.88, 1.12), 0.1, 4.0);
        sensor.noise_sigma = std::min(50.0, sensor.noise_sigma + rng.Uniform(0, 4));
        sensor.blur_sigma_px = rng.Bernoulli(0.3)
                                   ? std::min(10.0, sensor.blur_sigma_px + rng.Uniform(0.3, 1.0))
                                   : sensor.blur_sigma_px;
        sensor.noise_seed = rng.Next();
      }
      const Camera cam = LookAtCamera(o.width, o.height, fov, target, dist, off, az);
      writer.Add(renderer->Render(cam, o.rules, sensor));
      info.frame_scene.push_back(static_cast<int>(s));
    }
    SKYSWEEP_LOG(kInfo) << "synth dataset (" << mode << "): " << done << "/" << count << " images";
  }
  info.options_json = nlohmann::json(o).dump();
  writer.Finish(info);
}

}  // namespace

void RunSynthDataset(const DatasetOptions& options, std::uint64_t seed,
                     const std::string& out_dir) {
  ThrowIfInvalid(options.Validate());
  // Disjoint scene seeds: two independent streams, collisions (never seen) skipped explicitly.
  const int per = options.images_per_scene;
  const int n_train = (options.train + per - 1) / per, n_val = (options.val + per - 1) / per;
  std::set<std::uint64_t> used;
  auto draw = [&used](std::uint64_t stream, int n) {
    std::vector<std::uint64_t> out;
    Rng rng(stream);
    while (static_cast<int>(out.size()) < n) {
      const std::uint64_t s = rng.Next();
      if (used.insert(s).second) out.push_back(s);
    }
    return out;
  };
  const std::vector<std::uint64_t> train_seeds =
      draw(internal::Mix64(seed) ^ 0x747261696eULL, n_train);
  const std::vector<std::uint64_t> val_seeds = draw(internal::Mix64(seed) ^ 0x76616cULL, n_val);
  // Both splits go into one temporary parent that replaces out_dir at the end.
  const std::string parent_tmp =
      fs::path(out_dir).lexically_normal().string() + ".parts-" + std::to_string(::getpid());
  std::error_code ec;
  fs::remove_all(parent_tmp, ec);
  EnsureDirectory(parent_tmp);
  try {
    DatasetSplit(options, train_seeds, options.train, "dataset-train", parent_tmp + "/train");
    DatasetSplit(options, val_seeds, options.val, "dataset-val", parent_tmp + "/val");
    const std::string old = out_dir + ".old-" + std::to_string(::getpid());
    const bool had_old = fs::exists(out_dir);
    if (had_old) {
      fs::rename(out_dir, old, ec);
      SKYSWEEP_REQUIRE(!ec) << out_dir
                            << ": cannot move the existing folder aside: " << ec.message();
    }
    fs::rename(parent_tmp, out_dir, ec);
    SKYSWEEP_REQUIRE(!ec) << out_dir << ": cannot rename " << parent_tmp << ": " << ec.message();
    if (had_old) fs::remove_all(old, ec);
  } catch (...) {
    fs::remove_all(parent_tmp, ec);
    throw;
  }
}

}  // namespace skysweep::synth
