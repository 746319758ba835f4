// RoiTracker: a box's depth points carried into the next camera land where the building projects,
// ids persist through detections, and the detector schedule follows the options.
#include "roi_tracker.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

namespace skysweep::pipeline {
namespace {

// A nadir camera at height `h` above the plane z = 0, x offset `x`: world X maps to the image with
// z-depth h (R's columns are the camera axes: x right = world x, y down = world -y, z = world -z).
Camera NadirCamera(double x, double h = 100.0) {
  Matrix3d R;
  R << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  return Camera::FromIntrinsics(500, 500, 320, 240, 640, 480, R, Vector3d(x, 0, h));
}

// The depth map of the plane z = 0 (depth h) inside `box` (depth pixels = stored pixels), 0
// elsewhere.
ImageF32 DepthOfBox(const Roi& box, double h = 100.0) {
  ImageF32 depth(640, 480);
  depth.Fill(0.0f);
  const PixelRect px = box.CoveredPixels(640, 480);
  for (int y = px.y0; y < px.y1; ++y)
    for (int x = px.x0; x < px.x1; ++x) depth(x, y) = static_cast<float>(h);
  return depth;
}

TEST(RoiTrackerTest, CarriedBoxFollowsTheCameraMotion) {
  RoiTracker tracker{RoiTrackerOptions{}};
  const Camera a = NadirCamera(0);
  Roi detected(200, 150, 300, 230, 0.9f);
  const std::vector<Roi> rois = tracker.Merge({detected}, {});
  ASSERT_EQ(rois.size(), 1u);
  EXPECT_EQ(rois[0].building_id, 1);
  EXPECT_FALSE(rois[0].carried);
  tracker.Update(rois, 640, 480, DepthOfBox(detected).view(), a);
  // The camera moves 10 m in +x: at 100 m and f = 500 the ground shifts 50 px to the left.
  const Camera b = NadirCamera(10);
  const std::vector<Roi> carried = tracker.Predict(b);
  ASSERT_EQ(carried.size(), 1u);
  const Roi& c = carried[0];
  EXPECT_TRUE(c.carried);
  EXPECT_EQ(c.building_id, 1);
  EXPECT_FLOAT_EQ(c.score, 0.9f);
  const RoiTrackerOptions o;
  // The sampled pixel centres span the box to within the grid step; the margin grows the hull.
  EXPECT_NEAR(c.x0, 150 - o.margin_px, o.point_step_px + 1.0);
  EXPECT_NEAR(c.x1, 250 + o.margin_px, o.point_step_px + 1.0);
  EXPECT_NEAR(c.y0, 150 - o.margin_px, o.point_step_px + 1.0);
  EXPECT_NEAR(c.y1, 230 + o.margin_px, o.point_step_px + 1.0);
  ASSERT_EQ(c.outline.size(), 1u);
  EXPECT_GE(c.outline[0].size(), 4u);
}

TEST(RoiTrackerTest, DetectionOverlappingACarriedBuildingTakesItsId) {
  RoiTracker tracker{RoiTrackerOptions{}};
  const Camera a = NadirCamera(0);
  const Roi first(200, 150, 300, 230, 0.9f), second(400, 100, 450, 160, 0.8f);
  std::vector<Roi> rois = tracker.Merge({first, second}, {});
  tracker.Update(rois, 640, 480, DepthOfBox(first).view(), a);  // second: no depth -> dropped
  EXPECT_EQ(tracker.num_buildings(), 1);
  const Camera b = NadirCamera(10);
  const std::vector<Roi> carried = tracker.Predict(b);
  ASSERT_EQ(carried.size(), 1u);
  // The detector finds the carried building again (shifted a little) and a new one.
  const Roi again(148, 152, 252, 228, 0.95f), other(500, 300, 560, 380, 0.7f);
  rois = tracker.Merge({again, other}, carried);
  ASSERT_EQ(rois.size(), 2u);
  EXPECT_EQ(rois[0].building_id, 1);
  EXPECT_FALSE(rois[0].carried);
  EXPECT_EQ(rois[1].building_id, 3);  // ids are never reused (2 was the dropped one)
  // A carried building the detector misses stays, carried.
  rois = tracker.Merge({other}, carried);
  ASSERT_EQ(rois.size(), 2u);
  EXPECT_TRUE(rois[1].carried);
  EXPECT_EQ(rois[1].building_id, 1);
}

// Carried boxes never remove each other: a large building's box holding a small neighbour's keeps
// both, in either order; a carried box mostly inside a new detection is that detection's part.
TEST(RoiTrackerTest, NestedCarriedBoxesBothStay) {
  Roi big(0, 0, 300, 480, 0.9f), small(100, 100, 150, 150, 0.8f);
  big.carried = small.carried = true;
  big.building_id = 1;
  small.building_id = 2;
  for (const bool big_first : {true, false}) {
    RoiTracker tracker{RoiTrackerOptions{}};
    const std::vector<Roi> carried =
        big_first ? std::vector<Roi>{big, small} : std::vector<Roi>{small, big};
    EXPECT_EQ(tracker.Merge({}, carried).size(), 2u) << big_first;
  }
  RoiTracker tracker{RoiTrackerOptions{}};
  const std::vector<Roi> merged = tracker.Merge({Roi(90, 90, 400, 400, 0.95f)}, {small});
  ASSERT_EQ(merged.size(), 1u);  // `small` matched (its box lies in the detection's)
  EXPECT_EQ(merged[0].building_id, 2);
}

TEST(RoiTrackerTest, BuildingLeavingTheViewIsDropped) {
  RoiTracker tracker{RoiTrackerOptions{}};
  const Roi box(10, 150, 60, 230, 0.9f);
  const std::vector<Roi> rois = tracker.Merge({box}, {});
  tracker.Update(rois, 640, 480, DepthOfBox(box).view(), NadirCamera(0));
  EXPECT_EQ(tracker.Predict(NadirCamera(0)).size(), 1u);
  EXPECT_TRUE(tracker.Predict(NadirCamera(30)).empty());  // 150 px to the left: outside
}

TEST(RoiTrackerTest, DetectorScheduleAndNewView) {
  RoiTrackerOptions o;
  o.detect_every = 3;
  o.new_view_share = 0.25;
  RoiTracker tracker(o);
  const Camera a = NadirCamera(0);
  const std::vector<Roi> some = {Roi(0, 0, 10, 10)};
  EXPECT_EQ(tracker.NeedsDetection(a, 100, {}), DetectReason::kFirst);
  tracker.DetectorRan(a);
  tracker.Update({}, 640, 480, DepthOfBox(Roi()).view(), a);  // key-frame 0 done
  EXPECT_EQ(tracker.NeedsDetection(NadirCamera(2), 100, some), DetectReason::kNone);
  EXPECT_EQ(tracker.NeedsDetection(NadirCamera(2), 100, {}), DetectReason::kNothingCarried);
  // 40 m at 100 m height is 200 px of 640: ~31 % of the view is new ground.
  EXPECT_EQ(tracker.NeedsDetection(NadirCamera(40), 100, some), DetectReason::kNewView);
  tracker.Update({}, 640, 480, DepthOfBox(Roi()).view(), a);  // key-frame 1 done
  EXPECT_EQ(tracker.NeedsDetection(NadirCamera(2), 100, some), DetectReason::kNone);
  tracker.Update({}, 640, 480, DepthOfBox(Roi()).view(), a);  // key-frame 2 done
  EXPECT_EQ(tracker.NeedsDetection(NadirCamera(2), 100, some), DetectReason::kSchedule);
  EXPECT_NEAR(ShareOutsideView(NadirCamera(40), 100, a), 0.3125, 1e-9);
  EXPECT_DOUBLE_EQ(ShareOutsideView(a, 100, a), 0.0);
}

}  // namespace
}  // namespace skysweep::pipeline
