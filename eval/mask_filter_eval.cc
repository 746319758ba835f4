// Building masks filtering the selective depth, against ground truth (figures of docs/depth.md):
// synthetic flights (skysweep::synth, 960x540, frames 0..4, ref 2, scale 1, 128 planes, ranges
// from ground-truth surface points every 24 px like the synthetic COLMAP model's), scene seeds
// 7, 8 and 9 (none of them in the detector's training data, seeds 7001+). Two box sources:
//  * the ground-truth building boxes (non-ignored), outlines from the model's mask branch
//    (Detector::Outlines);
//  * the detector's own boxes and outlines (score >= 0.5).
// Over the pixels inside >= 1 box that have a depth before filtering: the share of building pixels
// (ground-truth instance mask != 0) that keep it, and of non-building pixels (ground, trees,
// cars) that keep it. Also the mean mask IoU of the outlines of the ground-truth boxes with their
// instance masks.
// Usage: mask_filter_eval [MODEL]   (default: models/building_mobilenetv3.skym)
#include <cstdio>
#include <string>
#include <vector>

#include "skysweep/depth/depth_engine.h"
#include "skysweep/detect/detector.h"
#include "skysweep/io/roi_mask.h"
#include "skysweep/synth/synth.h"

namespace {

using namespace skysweep;

struct Counts {
  long long building = 0, building_kept = 0, other = 0, other_kept = 0;
  void Add(const Counts& c) {
    building += c.building;
    building_kept += c.building_kept;
    other += c.other;
    other_kept += c.other_kept;
  }
};

Counts Measure(const synth::RenderedFrame& ref, const ImageF32& depth,
               const std::vector<Roi>& rois) {
  const int w = depth.width(), h = depth.height();
  const ImageU8 keep = OutlineKeepMask(rois, w, h);
  ImageU8 in_box(w, h, 1);
  in_box.Fill(0);
  for (const Roi& r : rois) {
    const PixelRect p = r.CoveredPixels(w, h);
    for (int y = p.y0; y < p.y1; ++y)
      for (int x = p.x0; x < p.x1; ++x) in_box(x, y) = 1;
  }
  Counts c;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (!in_box(x, y) || depth(x, y) <= 0) continue;
      if (ref.instance_mask(x, y) != 0) {
        ++c.building;
        c.building_kept += keep(x, y);
      } else {
        ++c.other;
        c.other_kept += keep(x, y);
      }
    }
  }
  return c;
}

// Mean over the boxes of the IoU of the outline's pixels with the instance's pixels.
double MeanMaskIou(const synth::RenderedFrame& ref, const std::vector<Roi>& rois,
                   const std::vector<int>& instances) {
  double sum = 0;
  for (std::size_t k = 0; k < rois.size(); ++k) {
    ImageU8 m(ref.image.width(), ref.image.height(), 1);
    m.Fill(0);
    FillOutline(rois[k].outline, MaskGrid{}, 1, &m);
    long long inter = 0, uni = 0;
    for (int y = 0; y < m.height(); ++y) {
      for (int x = 0; x < m.width(); ++x) {
        const bool a = m(x, y) != 0, b = ref.instance_mask(x, y) == instances[k];
        inter += a && b;
        uni += a || b;
      }
    }
    sum += uni > 0 ? static_cast<double>(inter) / uni : 0;
  }
  return rois.empty() ? 0 : sum / rois.size();
}

void Print(const char* what, const Counts& c) {
  std::printf(
      "  %-34s building px kept %.3f [target >= 0.95]  non-building px kept %.3f [target <= "
      "0.10]  (%lld building, %lld non-building px with depth in the boxes)\n",
      what, static_cast<double>(c.building_kept) / c.building,
      static_cast<double>(c.other_kept) / c.other, c.building, c.other);
}

}  // namespace

int main(int argc, char** argv) {
  const std::string model = argc > 1 ? argv[1] : "models/building_mobilenetv3.skym";
  const auto detector = detect::Detector::Load(model);
  if (!detector->has_masks()) {
    std::fprintf(stderr, "%s: the model has no mask head\n", model.c_str());
    return 1;
  }
  detect::DetectOptions detect_options;
  detect_options.num_threads = 2;
  Counts gt_total, det_total;
  double iou_sum = 0;
  int num_seeds = 0;
  for (const unsigned seed : {7u, 8u, 9u}) {
    synth::FlightOptions o;
    o.frames = 5;
    o.width = 960;
    o.height = 540;
    const std::vector<synth::RenderedFrame> frames = synth::RenderFlight(o, seed);
    const synth::RenderedFrame& ref = frames[2];
    const Bundle bundle = synth::FrameBundle(frames, 2);
    std::vector<Eigen::Vector3d> points;
    for (int y = 12; y < ref.depth.height(); y += 24)
      for (int x = 12; x < ref.depth.width(); x += 24)
        if (ref.depth(x, y) > 0)
          points.push_back(
              ref.camera.BackProject(Eigen::Vector2d(x + 0.5, y + 0.5), ref.depth(x, y)));
    std::vector<Roi> gt;
    std::vector<int> instances;
    for (const synth::BuildingBox& b : ref.boxes) {
      if (b.ignore) continue;
      gt.emplace_back(b.x0, b.y0, b.x1, b.y1);
      instances.push_back(b.instance);
    }
    depth::DepthOptions d;
    d.scale = 1.0;
    const depth::DepthRange range = depth::DepthRangeFromPoints(ref.camera, points);
    d.min_depth = range.min_depth;
    d.max_depth = range.max_depth;
    auto run = [&](const std::vector<Roi>& rois) {
      return depth::EstimateDepth(bundle, rois, d,
                                  depth::RoiDepthRangesFromPoints(ref.camera, rois, points));
    };
    // Ground-truth boxes, outlines from the mask branch.
    const std::vector<Roi> gt_outlined = detector->Outlines(ref.image.view(), gt, detect_options);
    const Counts g = Measure(ref, run(gt).depth, gt_outlined);
    const double iou = MeanMaskIou(ref, gt_outlined, instances);
    // The detector's boxes and outlines.
    const std::vector<Roi> det = detector->Detect(ref.image.view(), detect_options);
    const Counts t = Measure(ref, run(det).depth, det);
    std::printf("flight seed %u (%zu ground-truth boxes, %zu detections):\n", seed, gt.size(),
                det.size());
    Print("ground-truth boxes, mask outlines", g);
    std::printf("  %-34s mean mask IoU with the instance masks %.3f\n", "", iou);
    Print("detector boxes and outlines", t);
    gt_total.Add(g);
    det_total.Add(t);
    iou_sum += iou;
    ++num_seeds;
  }
  std::printf("all flights (model %s):\n", model.c_str());
  Print("ground-truth boxes, mask outlines", gt_total);
  std::printf("  %-34s mean mask IoU with the instance masks %.3f\n", "", iou_sum / num_seeds);
  Print("detector boxes and outlines", det_total);
  return 0;
}
