// `skysweep depth`: selective multi-view depth of one reference image (issue 4). Reads a COLMAP
// model, the bundle's images and optional RoIs, runs skysweep::depth::EstimateDepth and writes
// depth.pfm, depth.png (colourised), confidence.pfm, depth.ply and run.json into --out. Everything
// is computed before the first file is written, and each file is written atomically.
#include <CLI/CLI.hpp>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "commands/cli_parse.h"
#include "commands/commands.h"
#include "skysweep/core/bundle.h"
#include "skysweep/core/error.h"
#include "skysweep/core/logging.h"
#include "skysweep/core/parallel.h"
#include "skysweep/depth/depth_engine.h"
#include "skysweep/io/depth_io.h"
#include "skysweep/io/image_io.h"
#include "skysweep/io/point_cloud.h"
#include "skysweep/io/roi_json.h"
#include "skysweep/io/sparse_model.h"

namespace skysweep::apps {
namespace {

struct DepthCommandOptions {
  std::string sparse_dir;             // COLMAP model (text or binary)
  std::string images_dir;             // folder holding the images named in the model
  std::string ref;                    // reference image name
  std::vector<std::string> views;     // ref-2, ref-1, ref+1, ref+2 (empty: sequence order)
  std::string rois_path;              // RoI JSON (empty: full image)
  std::vector<double> depth_range;    // MIN, MAX metres (empty: from the sparse points)
  int ply_stride = 1;                 // write every N-th pixel (rows and columns) into depth.ply
  std::string out_dir;
  depth::DepthOptions engine;
};

BundleView LoadView(const SparseModel& model, const std::string& images_dir,
                    const std::string& name) {
  const ColmapImage* im = model.FindImage(name);
  SKYSWEEP_REQUIRE(im != nullptr) << "image '" << name << "' is not in the sparse model";
  BundleView v;
  v.name = name;
  v.image = ReadImageRgb(images_dir + "/" + name);
  Camera cam = model.CameraOf(im->id);
  if (cam.width() != v.image.width() || cam.height() != v.image.height()) {
    const double ax = static_cast<double>(v.image.width()) / cam.width();
    const double ay = static_cast<double>(v.image.height()) / cam.height();
    SKYSWEEP_REQUIRE(std::abs(ax - ay) < 1e-2 * ax)
        << "image " << images_dir << "/" << name << " is " << v.image.width() << "x"
        << v.image.height() << " but its camera is " << cam.width() << "x" << cam.height()
        << " (different aspect ratio)";
    SKYSWEEP_LOG(kInfo) << "depth: " << name << " camera rescaled from " << cam.width() << "x"
                        << cam.height() << " to the image size";
    cam = cam.Resized(v.image.width(), v.image.height());
  }
  v.camera = cam;
  return v;
}

// Every `stride`-th pixel (starting at stride / 2) and the exact camera of that subsampled grid.
void Subsample(const ImageF32& depth, const Camera& cam, int stride, ImageF32* out,
               Camera* out_cam) {
  const int w = depth.width() / stride, h = depth.height() / stride, c0 = stride / 2;
  out->Reset(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) (*out)(x, y) = depth(x * stride + c0, y * stride + c0);
  // Subsampled pixel centre u' = i + 0.5 is original u = stride * u' + (c0 + 0.5 - stride / 2.0).
  const double off = c0 + 0.5 - stride / 2.0;
  *out_cam = Camera::FromIntrinsics(cam.fx() / stride, cam.fy() / stride, (cam.cx() - off) / stride,
                                    (cam.cy() - off) / stride, w, h, cam.R(), cam.C());
}

}  // namespace

int RunDepthCommand(int argc, char** argv) {
  DepthCommandOptions o;
  bool no_lsd = false, no_refine = false;
  int planes = o.engine.TotalPlanes();
  CLI::App app("Selective multi-view plane-sweep depth of one reference image.", "skysweep depth");
  app.add_option("--sparse", o.sparse_dir, "COLMAP sparse model folder (text or binary)")
      ->required();
  app.add_option("--images", o.images_dir, "folder with the model's images")->required();
  app.add_option("--ref", o.ref, "reference image name")->required();
  app.add_option("--views", o.views,
                 "matching views ref-2,ref-1,ref+1,ref+2 (default: two before and two after the "
                 "reference in name order)")
      ->delimiter(',')
      ->expected(4);
  app.add_option("--rois", o.rois_path, "RoI JSON in input-image pixels (default: full image)");
  app.add_option("--scale", o.engine.scale, "processing scale (0, 1]")->capture_default_str();
  app.add_option("--planes", planes, "number of fronto-parallel planes")->capture_default_str();
  app.add_option("--depth-range", o.depth_range,
                 "MIN,MAX z-depth in metres (default: percentiles of the sparse points)")
      ->delimiter(',')
      ->expected(2);
  app.add_option("--p1", o.engine.p1, "SGM penalty P1 (Census bits per view)")
      ->capture_default_str();
  app.add_option("--p2", o.engine.p2, "SGM penalty P2 (Census bits per view)")
      ->capture_default_str();
  app.add_flag("--no-lsd", no_lsd, "constant P2 (no LSD-adaptive P2)");
  app.add_flag("--no-refine", no_refine, "no sub-plane refinement (the paper's WTA)");
  app.add_option("--threads", o.engine.num_threads, "worker threads (0 = all cores)")
      ->capture_default_str();
  app.add_option("--ply-stride", o.ply_stride, "write every N-th pixel into depth.ply")
      ->capture_default_str();
  app.add_option("--out", o.out_dir, "output folder")->required();
  if (const int code = ParseCommandLine(app, argc, argv, "depth"); code >= 0) return code;
  o.engine.plane_sets = {depth::PlaneSet{{0, 0, -1}, planes}};
  o.engine.lsd_adaptive_p2 = !no_lsd;
  o.engine.refine = !no_refine;
  SKYSWEEP_REQUIRE(o.ply_stride >= 1 && o.ply_stride <= 64)
      << "--ply-stride " << o.ply_stride << " must be in [1, 64]";

  // ---- inputs.
  const SparseModel model = ReadSparseModel(o.sparse_dir);
  const std::vector<std::string> names = model.ImageNamesInOrder();
  const BundleIndices idx = SelectBundle(names, o.ref, o.views);
  Bundle bundle;
  bundle.reference = LoadView(model, o.images_dir, names[idx.reference]);
  for (int v = 0; v < Bundle::kNumMatching; ++v) {
    bundle.matching[v] = LoadView(model, o.images_dir, names[idx.matching[v]]);
  }
  std::string range_source = "--depth-range";
  if (!o.depth_range.empty()) {
    o.engine.min_depth = o.depth_range[0];
    o.engine.max_depth = o.depth_range[1];
  } else {
    const int ref_id = model.FindImage(o.ref)->id;
    const std::vector<Eigen::Vector3d> points = model.PointsSeenBy(ref_id);
    SKYSWEEP_REQUIRE(!points.empty())
        << "sparse model " << o.sparse_dir << " has no 3D points seen by " << o.ref
        << " (e.g. an imported Strecha set): give --depth-range MIN,MAX";
    const depth::DepthRange r = depth::DepthRangeFromPoints(bundle.reference.camera, points);
    o.engine.min_depth = r.min_depth;
    o.engine.max_depth = r.max_depth;
    range_source = "sparse points (2-98 percentiles, 10% margin, " +
                   std::to_string(points.size()) + " points)";
  }
  std::vector<Roi> rois;
  if (!o.rois_path.empty()) {
    const RoiList list = ReadRoiJson(o.rois_path);
    SKYSWEEP_REQUIRE(list.width == 0 || (list.width == bundle.reference.image.width() &&
                                         list.height == bundle.reference.image.height()))
        << o.rois_path << ": boxes are for a " << list.width << "x" << list.height
        << " image but " << o.ref << " is " << bundle.reference.image.width() << "x"
        << bundle.reference.image.height();
    rois = list.rois;
  }
  if (const std::string e = o.engine.Validate(); !e.empty()) {
    SKYSWEEP_FAIL() << e;
  }

  // ---- compute.
  SKYSWEEP_LOG(kInfo) << "depth: " << o.ref << " (" << bundle.reference.image.width() << "x"
                      << bundle.reference.image.height() << ", scale " << o.engine.scale << ", "
                      << o.engine.TotalPlanes() << " planes, depth " << o.engine.min_depth << " - "
                      << o.engine.max_depth << " m, " << (rois.empty() ? 0 : rois.size())
                      << " RoIs, " << depth::ActiveSimdLevel() << ")";
  const depth::DepthResult r = depth::EstimateDepth(bundle, rois, o.engine);

  ImageF32 ply_depth;
  Camera ply_cam;
  if (o.ply_stride > 1) Subsample(r.depth, r.camera, o.ply_stride, &ply_depth, &ply_cam);

  nlohmann::json run;
  run["command"] = "depth";
  run["sparse"] = o.sparse_dir;
  run["images"] = o.images_dir;
  run["reference"] = bundle.reference.name;
  for (const auto& m : bundle.matching) run["views"].push_back(m.name);
  run["rois"] = o.rois_path;
  run["num_rois"] = rois.size();
  run["roi_area_share"] = r.roi_area_share;
  run["depth_range_source"] = range_source;
  run["options"] = o.engine;
  run["simd"] = depth::ActiveSimdLevel();
  run["threads"] = ResolveNumThreads(o.engine.num_threads);
  run["output_size"] = {r.depth.width(), r.depth.height()};
  for (const auto& [stage, ms] : r.timings.stages) run["timings_ms"][stage] = ms;
  run["timings_ms"]["total"] = r.timings.TotalMs();
  long long valid = 0;
  for (int y = 0; y < r.depth.height(); ++y)
    for (int x = 0; x < r.depth.width(); ++x) valid += r.depth(x, y) > 0;
  run["valid_pixels"] = valid;

  // ---- outputs.
  EnsureDirectory(o.out_dir);
  const std::string out = o.out_dir + "/";
  WritePfm(out + "depth.pfm", r.depth.view());
  WriteColorizedDepth(out + "depth.png", r.depth.view());
  WritePfm(out + "confidence.pfm", r.confidence.view());
  const long long points =
      o.ply_stride > 1 ? WriteDepthPly(out + "depth.ply", ply_depth.view(), ply_cam,
                                       bundle.reference.image.view())
                       : WriteDepthPly(out + "depth.ply", r.depth.view(), r.camera,
                                       bundle.reference.image.view());
  run["ply_points"] = points;
  WriteFileAtomically(out + "run.json", [&](const std::string& temp) {
    std::ofstream f(temp);
    f << run.dump(2) << "\n";
    SKYSWEEP_REQUIRE(f.good()) << "cannot write " << temp;
  });

  std::cout << "depth of " << o.ref << ": " << r.depth.width() << "x" << r.depth.height() << ", "
            << valid << " valid pixels, RoI share " << std::fixed << std::setprecision(3)
            << r.roi_area_share << ", " << std::setprecision(1) << r.timings.TotalMs() << " ms (";
  for (std::size_t i = 0; i < r.timings.stages.size(); ++i) {
    std::cout << (i ? ", " : "") << r.timings.stages[i].first << " " << r.timings.stages[i].second;
  }
  std::cout << ")\nwrote depth.pfm, depth.png, confidence.pfm, depth.ply (" << points
            << " points), run.json to " << o.out_dir << "\n";
  return 0;
}

}  // namespace skysweep::apps
