// Synthetic data sets: the paper's view protocol, continuous flights and detector data sets.
// Views follow Ruf et al. (ISPRS 2018), Sec. 4: off-nadir {0, 30, 60} deg x distance {100..300 m},
// 1920x1080; deviates in using procedural towns instead of GoogleEarth meshes.
//
// Output folder of every mode (written to DIR.tmp-XXXX next to DIR, renamed to DIR at the end):
//   images/NNNNNN.png     RGB, 8 bit (NNNNNN.jpg with FrameFileFormat::jpeg, as camera footage)
//   sparse/               COLMAP text model (cameras.txt: one PINHOLE per image, images.txt,
//                         points3D.txt with ground-truth surface points sampled every 24 px
//                         of each frame (coarser above 2.9 MP: at most 5000), tracked into the
//                         frames of the same scene where they are visible - like SfM points); image
//                         names "NNNNNN.png"
//   depth/NNNNNN.pfm      ground-truth z-depth, float32, metres, 0 = nothing hit
//   masks/NNNNNN.png      16-bit building instance ids, 0 = no building
//   annotations.json      COCO detection format, category 1 "building" (file_name relative to
//                         images/, image ids 1..N in frame order). One annotation per
//                         building with >= 1 visible pixel in an image; bbox [x, y, w, h] is
//                         exactly the extent of its visible mask pixels; area = visible pixels;
//                         segmentation = those pixels as polygons (COCO [[x, y, x, y, ...]]:
//                         vertices a quarter pixel inside the pixel edges, simplified to 0.5 px,
//                         so the pixels whose centre is inside are the mask's).
//                         Tiny and mostly hidden buildings (AnnotationRules) are
//                         kept with "iscrowd": 1 and "ignore": 1; buildings with no visible pixel
//                         get no annotation. Extra fields: instance_id, visible_fraction,
//                         in_image_fraction, truncated.
//   scene.json            mode, seed(s), every option: the same seed + options give
//                         byte-identical files on any thread count.
//   previews/             optional (--previews): colourised depth and box overlays.
#pragma once

#include <cstdint>
#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "skysweep/core/bundle.h"
#include "skysweep/core/camera.h"
#include "skysweep/core/error.h"
#include "skysweep/synth/render.h"
#include "skysweep/synth/town.h"
#include "skysweep/synth/town_changes.h"

namespace skysweep::synth {

// Focal length from a horizontal field of view: fx = fy = width / (2 tan(hfov / 2)),
// principal point at the image centre.
Camera MakeCamera(int width, int height, double hfov_deg, const Vector3d& centre,
                  const Vector3d& viewing_direction, const Vector3d& right_hint);
// Camera at `distance_m` from `target` looking at it with off-nadir angle `off_nadir_deg`
// (0 = straight down) from azimuth `azimuth_deg` (direction of view, clockwise from north).
Camera LookAtCamera(int width, int height, double hfov_deg, const Vector3d& target,
                    double distance_m, double off_nadir_deg, double azimuth_deg);

// How the frames (images/) are stored. Depth, masks and boxes stay exact either way.
struct FrameFileFormat {
  bool jpeg = false;      // false: lossless PNG; true: baseline JPEG (4:2:0), names NNNNNN.jpg
  int jpeg_quality = 95;  // JPEG quality, [1, 100]

  std::string Extension() const { return jpeg ? ".jpg" : ".png"; }
  FieldError Validate() const;
};

struct FlightOptions {
  int frames = 7;                 // number of images, [1, 100000]
  int width = 640, height = 360;  // image size, pixels, [16, 8192]
  double hfov_deg = 60.0;         // horizontal field of view, (5, 150)
  double altitude_m = 80.0;       // camera height above ground, (2, 5000]
  double off_nadir_deg = 45.0;    // tilt of the optical axis from straight down, [0, 80]
  // Distance between consecutive camera centres, metres, > 0. The default (about 3 % of the
  // viewing distance at the default altitude and tilt) suits five-image bundles.
  double speed_m_per_frame = 3.5;
  double heading_deg = 0.0;  // strip: flight direction, degrees clockwise from north
  // strip: viewing azimuth relative to the heading, degrees (90 = looking to the right side,
  // baselines across the line of sight; 0 = looking forward along the track).
  double look_offset_deg = 90.0;
  // false: straight oblique strip over the town centre, looking sideways-forward along the
  // heading; true: low orbit around the building nearest the town centre, looking at it.
  bool orbit = false;
  double orbit_radius_m = 60.0;  // orbit: horizontal distance from the building, > 0
  bool previews = false;         // also write previews/ (colourised depth, boxes overlay)
  FrameFileFormat format;        // PNG (default) or JPEG frames
  TownOptions town;
  RenderOptions render;
  AnnotationRules rules;
  // Two epochs (town_changes.h): changes_seed != 0 renders the town edited with that seed and
  // writes the original town as the city model: city_model/city.obj, city.gml, transform.json
  // and changes_gt.json (the exact labels, with the frames that see each building).
  std::uint64_t changes_seed = 0;
  TownChangeOptions changes;

  FieldError Validate() const;
};

// The cameras of a flight over `town` (deterministic, no rendering).
std::vector<Camera> FlightCameras(const Town& town, const FlightOptions& options);
// Generates the town of `seed` and renders the flight in memory (frames named NNNNNN.png).
std::vector<RenderedFrame> RenderFlight(const FlightOptions& options, std::uint64_t seed);
// The five-image bundle around frames[reference] (views ref-2, ref-1, ref+1, ref+2): views into
// the frames' images with their cameras; the frames must outlive it. reference in [2, size - 3].
Bundle FrameBundle(const std::vector<RenderedFrame>& frames, int reference);

struct ViewsOptions {
  int scenes = 1;                                   // number of towns (seeds seed, seed+1, ...)
  int width = 1920, height = 1080;                  // image size, pixels
  double hfov_deg = 60.0;                           // horizontal field of view
  std::vector<double> off_nadir_deg = {0, 30, 60};  // paper protocol
  std::vector<double> distance_m = {100, 150, 200, 250, 300};
  bool previews = false;  // also write previews/
  TownOptions town;
  RenderOptions render;
  AnnotationRules rules;

  FieldError Validate() const;
};

struct DatasetOptions {
  int train = 100, val = 20;                         // images per split, >= 0
  int width = 1024, height = 576;                    // image size, pixels
  int images_per_scene = 10;                         // images rendered per town, >= 1
  double min_distance_m = 60, max_distance_m = 350;  // viewing distance range
  double max_off_nadir_deg = 65;                     // off-nadir drawn from [0, max]
  double min_hfov_deg = 45, max_hfov_deg = 75;
  bool sensor_effects = true;  // random exposure, white balance, noise, blur per image
  bool vary_sun = true;        // random sun per scene
  bool previews = false;       // also write previews/ in each split
  TownOptions town;            // knobs are also jittered per scene (density, storeys)
  RenderOptions render;
  AnnotationRules rules;

  FieldError Validate() const;
};

// What a folder was made from (written to scene.json).
struct SceneInfo {
  std::string mode;                  // "views" | "flight" | "dataset-train" | "dataset-val"
  std::vector<std::uint64_t> seeds;  // town seeds used
  std::vector<int> frame_scene;      // per frame: index into seeds (may be empty: all 0)
  std::string options_json;          // the mode's options as a JSON text (copied verbatim)
};

// Streams frames into an output folder (layout above) without keeping them in memory. Files go
// to a temporary sibling folder "<out_dir>.tmp-<pid>"; Finish() writes sparse/, annotations.json
// and scene.json and renames it to out_dir (replacing an existing out_dir only then). If the
// writer is destroyed without Finish(), the temporary folder is removed.
class SynthFolderWriter {
 public:
  // previews: also write previews/NNNNNN_depth.png (colourised, red = near) and
  // previews/NNNNNN_boxes.png (BoxOverlay) - for looking at, not part of the ground truth.
  explicit SynthFolderWriter(const std::string& out_dir, bool previews = false,
                             FrameFileFormat format = {});
  ~SynthFolderWriter();
  SynthFolderWriter(const SynthFolderWriter&) = delete;
  SynthFolderWriter& operator=(const SynthFolderWriter&) = delete;
  // Writes image, depth and mask of the next frame (numbered 000000, 000001, ...).
  void Add(const RenderedFrame& frame);
  void Finish(const SceneInfo& info);
  int num_frames() const;
  // The folder the files are written to before Finish() renames it to out_dir (for extra files).
  const std::string& staging_dir() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

// The image with building masks tinted and boxes drawn (green: kept, yellow: ignore). RGB.
ImageU8 BoxOverlay(const RenderedFrame& frame);

// Convenience: all frames at once.
void WriteSynthFolder(const std::vector<RenderedFrame>& frames, const SceneInfo& info,
                      const std::string& out_dir);

// The CLI entry points (`skysweep synth views|flight|dataset`). Seeds: views uses seed + k for
// scene k; dataset derives disjoint train and val scene seeds from `seed`.
void RunSynthViews(const ViewsOptions& options, std::uint64_t seed, const std::string& out_dir);
void RunSynthFlight(const FlightOptions& options, std::uint64_t seed, const std::string& out_dir);
void RunSynthDataset(const DatasetOptions& options, std::uint64_t seed, const std::string& out_dir);

// One `skysweep synth` run: its mode and that mode's options, seed and output folder.
enum class SynthMode { kViews, kFlight, kDataset };
struct SynthRequest {
  SynthMode mode = SynthMode::kFlight;
  ViewsOptions views;      // kViews
  FlightOptions flight;    // kFlight
  DatasetOptions dataset;  // kDataset
  std::uint64_t seed = 1;
  std::string out_dir;
  // JSON options of the mode, or a scene.json holding them, to repeat a run: its values replace
  // the mode's options except render.num_threads (the files do not depend on it).
  std::string options_file;
  bool no_shadows = false;  // no cast shadows, also over an options file
};
// Runs the request's mode (RunSynthViews / RunSynthFlight / RunSynthDataset).
void RunSynth(const SynthRequest& request);

void to_json(nlohmann::json& j, const FlightOptions& o);
void from_json(const nlohmann::json& j, FlightOptions& o);
void to_json(nlohmann::json& j, const ViewsOptions& o);
void from_json(const nlohmann::json& j, ViewsOptions& o);
void to_json(nlohmann::json& j, const DatasetOptions& o);
void from_json(const nlohmann::json& j, DatasetOptions& o);

}  // namespace skysweep::synth
