// RoI propagation between key-frames (roi_tracker.h): projection of each building's depth points,
// convex hull (OpenCV), id matching by overlap, and the detector schedule.
#include "roi_tracker.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "skysweep/core/error.h"
#include "skysweep/core/state_bytes.h"
#include "skysweep/io/roi_mask.h"

namespace skysweep::pipeline {

const char* ToString(DetectReason reason) {
  switch (reason) {
    case DetectReason::kNone:
      return "carried";
    case DetectReason::kFirst:
      return "first";
    case DetectReason::kSchedule:
      return "schedule";
    case DetectReason::kNewView:
      return "new view";
    case DetectReason::kNothingCarried:
      return "nothing carried";
  }
  return "?";
}

RoiTracker::RoiTracker(const RoiTrackerOptions& options) : options_(options) {
  SKYSWEEP_REQUIRE(options.detect_every >= 1) << "detect_every must be >= 1";
  SKYSWEEP_REQUIRE(options.new_view_share >= 0 && options.new_view_share <= 1)
      << "new_view_share must be in [0, 1]";
  SKYSWEEP_REQUIRE(options.point_step_px >= 1 && options.min_points >= 3 &&
                   options.max_misses >= 1 && options.margin_px >= 0 && options.match_iou > 0 &&
                   options.match_iou <= 1)
      << "invalid RoI tracker options";
}

RoiTracker::Building* RoiTracker::Find(int id) {
  for (Building& b : buildings_)
    if (b.id == id) return &b;
  return nullptr;
}

namespace {

// The hull of `pixels`, grown by `margin` away from its centroid, clipped to the image; the box
// also encloses `extent` (clipped).
Roi HullRoi(const std::vector<cv::Point2f>& pixels, const std::vector<cv::Point2f>& extent,
            double margin, int width, int height) {
  std::vector<cv::Point2f> hull;
  cv::convexHull(pixels, hull);
  double cx = 0, cy = 0;
  for (const cv::Point2f& p : hull) cx += p.x, cy += p.y;
  cx /= static_cast<double>(hull.size());
  cy /= static_cast<double>(hull.size());
  Polygon polygon;
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (const cv::Point2f& p : hull) {
    const double dx = p.x - cx, dy = p.y - cy, r = std::hypot(dx, dy);
    const double grow = r > 1e-9 ? margin / r : 0.0;
    const double x = std::clamp(p.x + dx * grow, 0.0, static_cast<double>(width));
    const double y = std::clamp(p.y + dy * grow, 0.0, static_cast<double>(height));
    polygon.push_back({x, y});
    x0 = std::min(x0, x), y0 = std::min(y0, y), x1 = std::max(x1, x), y1 = std::max(y1, y);
  }
  for (const cv::Point2f& p : extent) {
    const double x = std::clamp<double>(p.x, 0.0, width), y = std::clamp<double>(p.y, 0.0, height);
    x0 = std::min(x0, x), y0 = std::min(y0, y), x1 = std::max(x1, x), y1 = std::max(y1, y);
  }
  Roi roi(x0, y0, x1, y1);
  if (polygon.size() >= 3) roi.outline.push_back(std::move(polygon));
  return roi;
}

// Share of the smaller box inside both.
double OverlapOfSmaller(const Roi& a, const Roi& b) {
  const double inter = Intersection(a, b).area();
  const double smaller = std::min(a.area(), b.area());
  return smaller > 0 ? inter / smaller : 0.0;
}

// Share of `a` inside `b`.
double ShareInside(const Roi& a, const Roi& b) {
  return a.area() > 0 ? Intersection(a, b).area() / a.area() : 0.0;
}

}  // namespace

std::vector<Roi> RoiTracker::Predict(const Camera& camera) const {
  std::vector<Roi> out;
  const int w = camera.width(), h = camera.height();
  for (const Building& b : buildings_) {
    std::vector<cv::Point2f> pixels;
    for (const Vector3d& X : b.points) {
      const std::optional<Vector2d> p = camera.Project(X);
      if (p && camera.InImage(*p)) pixels.emplace_back(p->x(), p->y());
    }
    if (static_cast<int>(pixels.size()) < options_.min_points) continue;
    std::vector<cv::Point2f> extent;
    for (const Vector3d& X : b.corners)
      if (const std::optional<Vector2d> p = camera.Project(X)) extent.emplace_back(p->x(), p->y());
    Roi roi = HullRoi(pixels, extent, options_.margin_px, w, h);
    if (roi.empty() || roi.width() < 2 || roi.height() < 2) continue;
    roi.score = b.score;
    roi.building_id = b.id;
    roi.carried = true;
    out.push_back(std::move(roi));
  }
  return out;
}

double ShareOutsideView(const Camera& camera, double depth, const Camera& previous) {
  constexpr int kGrid = 16;
  int outside = 0, total = 0;
  for (int j = 0; j < kGrid; ++j)
    for (int i = 0; i < kGrid; ++i) {
      const Vector2d pixel((i + 0.5) * camera.width() / kGrid, (j + 0.5) * camera.height() / kGrid);
      const std::optional<Vector2d> p = previous.Project(camera.BackProject(pixel, depth));
      ++total;
      outside += !(p && previous.InImage(*p));
    }
  return static_cast<double>(outside) / total;
}

DetectReason RoiTracker::NeedsDetection(const Camera& camera, double mean_depth,
                                        const std::vector<Roi>& carried) const {
  if (since_detection_ < 0) return DetectReason::kFirst;
  if (since_detection_ >= options_.detect_every) return DetectReason::kSchedule;
  if (carried.empty()) return DetectReason::kNothingCarried;
  if (ShareOutsideView(camera, mean_depth, detection_camera_) > options_.new_view_share)
    return DetectReason::kNewView;
  return DetectReason::kNone;
}

void RoiTracker::DetectorRan(const Camera& camera) {
  since_detection_ = 0;
  detection_camera_ = camera;
}

std::vector<Roi> RoiTracker::Merge(const std::vector<Roi>& detected,
                                   const std::vector<Roi>& carried) {
  // Greedy matching, best overlap first.
  struct Pair {
    double iou;
    int d, c;
  };
  std::vector<Pair> pairs;
  for (int d = 0; d < static_cast<int>(detected.size()); ++d)
    for (int c = 0; c < static_cast<int>(carried.size()); ++c) {
      const double iou = IoU(detected[d], carried[c]);
      if (iou >= options_.match_iou || OverlapOfSmaller(detected[d], carried[c]) >= 0.7)
        pairs.push_back({iou, d, c});
    }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.iou > b.iou; });
  std::vector<int> id_of(detected.size(), 0);
  std::vector<bool> carried_used(carried.size(), false);
  for (const Pair& p : pairs) {
    if (id_of[p.d] != 0 || carried_used[p.c]) continue;
    id_of[p.d] = carried[p.c].building_id;
    carried_used[p.c] = true;
  }
  std::vector<Roi> out;
  for (std::size_t d = 0; d < detected.size(); ++d) {
    Roi r = detected[d];
    r.carried = false;
    if (id_of[d] == 0) {
      r.building_id = next_id_++;
      Building b;
      b.id = r.building_id;
      buildings_.push_back(b);
    } else {
      r.building_id = id_of[d];
    }
    if (Building* b = Find(r.building_id)) b->score = r.score;
    out.push_back(std::move(r));
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const Roi& a, const Roi& b) { return a.score > b.score; });
  // A carried box that lies mostly inside an unmatched detection is that detection's part; carried
  // boxes never remove each other (a large building's box holds its small neighbours' in an
  // oblique view).
  const std::size_t num_detected = out.size();
  for (std::size_t c = 0; c < carried.size(); ++c) {
    if (carried_used[c]) continue;
    const auto holds_it = [&](const Roi& kept) { return ShareInside(carried[c], kept) >= 0.7; };
    if (std::none_of(out.begin(), out.begin() + num_detected, holds_it)) out.push_back(carried[c]);
  }
  return out;
}

void RoiTracker::Update(const std::vector<Roi>& rois, int stored_width, int stored_height,
                        ImageView<const float> depth, const Camera& depth_camera) {
  if (since_detection_ >= 0) ++since_detection_;
  const double sx = static_cast<double>(depth.width) / stored_width;
  const double sy = static_cast<double>(depth.height) / stored_height;
  std::vector<int> updated;
  for (const Roi& stored : rois) {
    Building* b = Find(stored.building_id);
    if (b == nullptr) continue;
    const Roi r = stored.Scaled(sx, sy).Clipped(depth.width, depth.height);
    const PixelRect px = r.CoveredPixels(depth.width, depth.height);
    if (px.empty()) continue;
    // The outline's pixels in the box (all of the box without one).
    ImageU8 inside(px.width(), px.height(), 1);
    inside.Fill(r.outline.empty() ? 1 : 0);
    if (!r.outline.empty())
      FillOutline(r.outline, MaskGrid{double(px.x0), double(px.y0)}, 1, &inside);
    std::vector<Vector3d> points;
    const int step = options_.point_step_px;
    for (int y = px.y0; y < px.y1; y += step)
      for (int x = px.x0; x < px.x1; x += step) {
        const float z = depth(x, y);
        // Outside the outline, filtered by the mask, low confidence or no hit: no point.
        if (!(z > 0) || inside(x - px.x0, y - px.y0) == 0) continue;
        points.push_back(depth_camera.BackProject(Vector2d(x + 0.5, y + 0.5), z));
      }
    if (static_cast<int>(points.size()) >= options_.min_points) {
      std::vector<double> depths;
      for (const Vector3d& X : points) depths.push_back(depth_camera.WorldToCamera(X).z());
      std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
      const double median = depths[depths.size() / 2];
      b->corners.clear();
      for (const auto& [cx, cy] : {std::pair{r.x0, r.y0}, {r.x1, r.y0}, {r.x1, r.y1}, {r.x0, r.y1}})
        b->corners.push_back(depth_camera.BackProject(Vector2d(cx, cy), median));
      b->points = std::move(points);
      b->misses = 0;
    } else {
      ++b->misses;
    }
    updated.push_back(b->id);
  }
  // Buildings not in this key-frame's RoIs, or whose depth stayed empty too often, are dropped.
  std::erase_if(buildings_, [&](const Building& b) {
    const bool seen = std::find(updated.begin(), updated.end(), b.id) != updated.end();
    return !seen || b.misses >= options_.max_misses || b.points.empty();
  });
}

namespace {

void PutPoints(const std::vector<Vector3d>& points, StateWriter* w) {
  std::vector<double> flat;
  flat.reserve(points.size() * 3);
  for (const Vector3d& p : points) flat.insert(flat.end(), {p.x(), p.y(), p.z()});
  w->PutVector(flat);
}

std::vector<Vector3d> GetPoints(StateReader* r) {
  std::vector<double> flat;
  r->GetVector(&flat);
  SKYSWEEP_REQUIRE(flat.size() % 3 == 0)
      << r->source() << ": point list of " << flat.size() << " numbers is not a list of 3D points";
  std::vector<Vector3d> points(flat.size() / 3);
  for (std::size_t i = 0; i < points.size(); ++i) {
    points[i] = Vector3d(flat[3 * i], flat[3 * i + 1], flat[3 * i + 2]);
  }
  return points;
}

void PutCamera(const Camera& c, StateWriter* w) {
  const Matrix3d K = c.K(), R = c.R();
  const Vector3d C = c.C();
  w->PutVector(std::vector<double>(K.data(), K.data() + 9));
  w->PutVector(std::vector<double>(R.data(), R.data() + 9));
  w->PutVector(std::vector<double>(C.data(), C.data() + 3));
  w->Put<std::int32_t>(c.width());
  w->Put<std::int32_t>(c.height());
}

Camera GetCamera(StateReader* r) {
  std::vector<double> k, rot, c;
  r->GetVector(&k);
  r->GetVector(&rot);
  r->GetVector(&c);
  std::int32_t width = 0, height = 0;
  r->Get(&width);
  r->Get(&height);
  SKYSWEEP_REQUIRE(k.size() == 9 && rot.size() == 9 && c.size() == 3)
      << r->source() << ": camera record has the wrong size";
  return Camera(Eigen::Map<const Matrix3d>(k.data()), Eigen::Map<const Matrix3d>(rot.data()),
                Eigen::Map<const Vector3d>(c.data()), width, height);
}

constexpr std::uint32_t kTrackerStateVersion = 1;

}  // namespace

std::string RoiTracker::SaveState() const {
  StateWriter w;
  w.Put(kTrackerStateVersion);
  w.Put<std::int32_t>(next_id_);
  w.Put<std::int32_t>(since_detection_);
  if (since_detection_ >= 0) PutCamera(detection_camera_, &w);
  w.Put<std::uint64_t>(buildings_.size());
  for (const Building& b : buildings_) {
    w.Put<std::int32_t>(b.id);
    w.Put(b.score);
    w.Put<std::int32_t>(b.misses);
    PutPoints(b.points, &w);
    PutPoints(b.corners, &w);
  }
  return w.Take();
}

void RoiTracker::LoadState(std::string_view bytes, const std::string& source) {
  StateReader r(bytes, source);
  std::uint32_t version = 0;
  r.Get(&version);
  SKYSWEEP_REQUIRE(version == kTrackerStateVersion)
      << source << ": RoI tracker state version " << version << ", expected "
      << kTrackerStateVersion;
  std::int32_t next_id = 0, since = 0;
  r.Get(&next_id);
  r.Get(&since);
  Camera camera;
  if (since >= 0) camera = GetCamera(&r);
  std::uint64_t n = 0;
  r.Get(&n);
  std::vector<Building> buildings;
  for (std::uint64_t i = 0; i < n; ++i) {
    Building b;
    std::int32_t id = 0, misses = 0;
    r.Get(&id);
    r.Get(&b.score);
    r.Get(&misses);
    b.id = id;
    b.misses = misses;
    b.points = GetPoints(&r);
    b.corners = GetPoints(&r);
    buildings.push_back(std::move(b));
  }
  SKYSWEEP_REQUIRE(r.AtEnd()) << source << ": unexpected bytes after the RoI tracker state";
  next_id_ = next_id;
  since_detection_ = since;
  detection_camera_ = camera;
  buildings_ = std::move(buildings);
}

}  // namespace skysweep::pipeline
