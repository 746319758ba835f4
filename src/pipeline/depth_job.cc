// Depth of one reference image from files (depth_job.h).
#include "skysweep/pipeline/depth_job.h"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "frame_input.h"
#include "mask_filter.h"
#include "roi_source.h"
#include "skysweep/core/bundle.h"
#include "skysweep/core/error.h"
#include "skysweep/core/logging.h"
#include "skysweep/core/parallel.h"
#include "skysweep/io/depth_io.h"
#include "skysweep/io/image_io.h"
#include "skysweep/io/point_cloud.h"
#include "skysweep/io/roi_json.h"
#include "skysweep/io/roi_mask.h"
#include "skysweep/io/sparse_model.h"

namespace skysweep::pipeline {
namespace {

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

// The five images of the bundle with their cameras, read at the depth resolution when the scale is
// <= 1/2 (ReadFrameImageForScale, the policy of RunPipeline); `images` owns the pixels and
// `stored` receives the reference's stored size.
Bundle LoadBundle(const DepthRequest& r, const SparseModel& model, std::array<ImageU8, 5>* images,
                  int* stored_width, int* stored_height) {
  const std::vector<std::string> names = model.ImageNamesInOrder();
  const BundleIndices idx = SelectBundle(names, r.reference, r.views);
  auto load = [&](int index, int slot) {
    const std::string& name = names[index];
    const ColmapImage* im = model.FindImage(name);
    SKYSWEEP_REQUIRE(im != nullptr) << "image '" << name << "' is not in the sparse model";
    ScaledFrameImage frame = ReadFrameImageForScale(r.images_dir, name, model.CameraOf(im->id),
                                                    r.sparse_dir, r.depth.scale);
    if (slot == 0) *stored_width = frame.stored_width, *stored_height = frame.stored_height;
    BundleView v;
    v.name = name;
    v.camera = frame.camera;
    (*images)[slot] = std::move(frame.image);
    v.image = (*images)[slot].view();
    return v;
  };
  Bundle bundle;
  bundle.reference = load(idx.reference, 0);
  for (int v = 0; v < Bundle::kNumMatching; ++v) bundle.matching[v] = load(idx.matching[v], v + 1);
  return bundle;
}

// The RoIs of the request (stored-image pixels, as the file says) in the pixels of `reference`.
std::vector<Roi> LoadRois(const DepthRequest& r, const BundleView& reference, int stored_width,
                          int stored_height) {
  if (r.rois_path.empty()) return {};
  const RoiList list = ReadRoiJson(r.rois_path);
  SKYSWEEP_REQUIRE(list.width == 0 || (list.width == stored_width && list.height == stored_height))
      << r.rois_path << ": boxes are for a " << list.width << "x" << list.height << " image but "
      << reference.name << " is " << stored_width << "x" << stored_height;
  return RoisResized(list.rois, stored_width, stored_height, reference.image.width,
                     reference.image.height);
}

nlohmann::json RunJson(const DepthRequest& r, const DepthRunResult& out) {
  nlohmann::json run;
  run["command"] = "depth";
  run["sparse"] = r.sparse_dir;
  run["images"] = r.images_dir;
  run["reference"] = out.reference;
  for (const auto& m : out.views) run["views"].push_back(m);
  run["rois"] = r.rois_path;
  run["num_rois"] = out.num_rois;
  run["roi_area_share"] = out.depth.roi_area_share;
  run["matched_whole_image"] = out.depth.matched_whole_image;
  run["roi_sweeps"] = out.depth.roi_sweeps;
  run["depth_range_source"] = out.depth_range_source;
  run["options"] = out.options;
  run["simd"] = depth::ActiveSimdLevel();
  run["threads"] = ResolveNumThreads(out.options.num_threads);
  run["output_size"] = {out.depth.depth.width(), out.depth.depth.height()};
  for (const auto& [stage, ms] : out.depth.timings.stages) run["timings_ms"][stage] = ms;
  run["timings_ms"]["total"] = out.depth.timings.TotalMs();
  run["valid_pixels"] = out.valid_pixels;
  run["mask_filter"] = r.mask_filter;
  run["masked_out_pixels"] = out.masked_out_pixels;
  return run;
}

// What RunDepth reads: the sparse model, the bundle (its pixels owned by `images`), the stored
// size of the reference image and the RoIs in the pixels of the bundle's reference.
struct DepthInputs {
  SparseModel model;
  std::array<ImageU8, 5> images;
  Bundle bundle;
  int stored_width = 0, stored_height = 0;
  std::vector<Roi> rois;
};

// What the compute step leaves for the files: the point-cloud grid (ply_stride > 1) and run.json.
struct ComputedDepth {
  ImageF32 ply_depth;
  Camera ply_camera;
  nlohmann::json run;
};

// Reads the inputs and fills the names, the options and the depth range of `out`.
void ReadDepthInputs(const DepthRequest& r, DepthInputs* in, DepthRunResult* out) {
  in->model = ReadSparseModel(r.sparse_dir);
  const SparseModel& model = in->model;
  in->bundle = LoadBundle(r, model, &in->images, &in->stored_width, &in->stored_height);
  const Bundle& bundle = in->bundle;
  out->reference = bundle.reference.name;
  for (int v = 0; v < Bundle::kNumMatching; ++v) out->views[v] = bundle.matching[v].name;
  out->options = r.depth;
  if (r.min_depth > 0) {
    out->options.min_depth = r.min_depth;
    out->options.max_depth = r.max_depth;
    out->depth_range_source = "fixed";
  } else {
    const ColmapImage& ref = *model.FindImage(bundle.reference.name);
    const depth::DepthRange range =
        DepthRangeOfImage(model, r.sparse_dir, ref.id, ref.name, bundle.reference.camera);
    out->options.min_depth = range.min_depth;
    out->options.max_depth = range.max_depth;
    out->depth_range_source = "sparse points (2-98 percentiles, 10% margin, " +
                              std::to_string(model.PointsSeenBy(ref.id).size()) + " points)";
  }
  in->rois = LoadRois(r, bundle.reference, in->stored_width, in->stored_height);
  out->num_rois = static_cast<int>(in->rois.size());
}

// The depth map (filtered by the RoI outlines when asked), its valid pixels and run.json.
ComputedDepth ComputeDepth(const DepthRequest& r, const DepthInputs& in, DepthRunResult* out) {
  const Bundle& bundle = in.bundle;
  const std::vector<Roi>& rois = in.rois;
  SKYSWEEP_LOG(kInfo) << "depth: " << out->reference << " (" << bundle.reference.image.width << "x"
                      << bundle.reference.image.height << ", scale " << out->options.scale << ", "
                      << out->options.TotalPlanes() << " planes, depth " << out->options.min_depth
                      << " - " << out->options.max_depth << " m, " << rois.size() << " RoIs, "
                      << depth::ActiveSimdLevel() << ")";
  const ColmapImage& ref_image = *in.model.FindImage(bundle.reference.name);
  const std::vector<depth::DepthRange> roi_ranges =
      out->options.per_roi_planes && !rois.empty()
          ? depth::RoiDepthRangesFromPoints(bundle.reference.camera, rois,
                                            in.model.PointsSeenBy(ref_image.id))
          : std::vector<depth::DepthRange>{};
  // Frames read at the depth resolution are matched at scale 1 (the same maps and camera).
  const bool reduced = bundle.reference.image.width != in.stored_width;
  depth::DepthOptions engine_options = out->options;
  if (reduced) engine_options.scale = 1.0;
  out->depth = depth::EstimateDepth(bundle, rois, engine_options, roi_ranges);
  if (r.mask_filter) {
    out->masked_out_pixels = FilterDepthByOutlines(rois, bundle.reference.image.width,
                                                   bundle.reference.image.height, &out->depth);
  }
  const depth::DepthResult& d = out->depth;
  for (int y = 0; y < d.depth.height(); ++y)
    for (int x = 0; x < d.depth.width(); ++x) out->valid_pixels += d.depth(x, y) > 0;
  ComputedDepth c;
  if (r.ply_stride > 1) Subsample(d.depth, d.camera, r.ply_stride, &c.ply_depth, &c.ply_camera);
  c.run = RunJson(r, *out);
  return c;
}

// Writes depth.pfm, depth.png, confidence.pfm, mask.png (RoIs with outlines), depth.ply and
// run.json to r.out_dir.
void WriteDepthOutputs(const DepthRequest& r, const DepthInputs& in, ComputedDepth* c,
                       DepthRunResult* out) {
  const BundleView& reference = in.bundle.reference;
  const depth::DepthResult& d = out->depth;
  EnsureDirectory(r.out_dir);
  const std::string dir = r.out_dir + "/";
  WritePfm(dir + "depth.pfm", d.depth.view());
  WriteColorizedDepth(dir + "depth.png", d.depth.view());
  WritePfm(dir + "confidence.pfm", d.confidence.view());
  if (AnyOutline(in.rois)) {
    const std::vector<Roi> at_depth = RoisResized(
        in.rois, reference.image.width, reference.image.height, d.depth.width(), d.depth.height());
    WriteImage16(dir + "mask.png",
                 RasterizeOutlines(at_depth, d.depth.width(), d.depth.height()).view());
  }
  out->ply_points =
      r.ply_stride > 1
          ? WriteDepthPly(dir + "depth.ply", c->ply_depth.view(), c->ply_camera, reference.image)
          : WriteDepthPly(dir + "depth.ply", d.depth.view(), d.camera, reference.image);
  c->run["ply_points"] = out->ply_points;
  WriteFileAtomically(dir + "run.json", [&](const std::string& temp) {
    std::ofstream f(temp);
    f << c->run.dump(2) << "\n";
    SKYSWEEP_REQUIRE(f.good()) << "cannot write " << temp;
  });
}

}  // namespace

FieldError DepthRequest::Validate() const {
  if (sparse_dir.empty()) return {"sparse_dir", "is required"};
  if (images_dir.empty()) return {"images_dir", "is required"};
  if (reference.empty()) return {"reference", "is required"};
  if (out_dir.empty()) return {"out_dir", "is required"};
  if (!views.empty() && views.size() != 4) {
    return InvalidField("views") << "must name 4 images (ref-2, ref-1, ref+1, ref+2), got "
                                 << views.size();
  }
  if (FieldError e = ValidateFixedDepthRange(min_depth, max_depth); !e.empty()) return e;
  if (ply_stride < 1 || ply_stride > 64) {
    return InvalidField("ply_stride") << "= " << ply_stride << " must be in [1, 64]";
  }
  return ValidateDepthOptionsWithoutRange(depth).Prefixed("depth");
}

DepthRunResult RunDepth(const DepthRequest& r) {
  ThrowIfInvalid(r.Validate());
  DepthInputs in;
  DepthRunResult out;
  ReadDepthInputs(r, &in, &out);
  ComputedDepth computed = ComputeDepth(r, in, &out);
  WriteDepthOutputs(r, in, &computed, &out);
  return out;
}

}  // namespace skysweep::pipeline
