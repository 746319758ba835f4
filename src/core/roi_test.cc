#include "skysweep/core/roi.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "skysweep/core/error.h"

namespace skysweep {
namespace {

Roi Box(double x0, double y0, double x1, double y1, float score = 1.0f) {
  Roi r;
  r.x0 = x0;
  r.y0 = y0;
  r.x1 = x1;
  r.y1 = y1;
  r.score = score;
  return r;
}

TEST(RoiTest, AreaUsesExclusiveEnd) {
  const Roi whole = Box(0, 0, 640, 480);
  EXPECT_DOUBLE_EQ(whole.area(), 640.0 * 480.0);
  EXPECT_TRUE(Box(5, 5, 5, 10).empty());
  EXPECT_DOUBLE_EQ(Box(5, 5, 4, 10).area(), 0.0);
}

TEST(RoiTest, ClipScaleCoveredPixels) {
  const Roi r = Box(-10.5, 3.2, 50.5, 700);
  const Roi c = r.Clipped(640, 480);
  EXPECT_DOUBLE_EQ(c.x0, 0);
  EXPECT_DOUBLE_EQ(c.y1, 480);
  const Roi s = Box(10, 20, 30, 40).Scaled(0.5);
  EXPECT_DOUBLE_EQ(s.x0, 5);
  EXPECT_DOUBLE_EQ(s.y1, 20);
  const PixelRect p = Box(2.5, 3.0, 7.2, 9.0).CoveredPixels(100, 100);
  EXPECT_EQ(p, (PixelRect{2, 3, 8, 9}));
  EXPECT_EQ(p.area(), 6 * 6);
  EXPECT_TRUE(Box(200, 200, 300, 300).CoveredPixels(100, 100).empty());
}

TEST(RoiTest, CoveredPixelsOfHugeAndNonFiniteBoxes) {
  // Coordinates far outside int range clamp to the image instead of overflowing the cast.
  EXPECT_EQ(Box(-1e12, -1e300, 1e12, 1e300).CoveredPixels(640, 480), (PixelRect{0, 0, 640, 480}));
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(Box(-inf, 5, inf, 7).CoveredPixels(640, 480), (PixelRect{0, 5, 640, 7}));
  EXPECT_TRUE(Box(1e12, 0, 2e12, 10).CoveredPixels(640, 480).empty());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(Box(nan, 0, 10, 10).CoveredPixels(640, 480).empty());
  EXPECT_TRUE(Box(0, 0, nan, 10).CoveredPixels(640, 480).empty());
}

TEST(RoiTest, IntersectionUnionIoU) {
  const Roi a = Box(0, 0, 10, 10, 0.4f);
  const Roi b = Box(5, 5, 15, 15, 0.9f);
  const Roi i = Intersection(a, b);
  EXPECT_DOUBLE_EQ(i.area(), 25);
  const Roi u = Union(a, b);
  EXPECT_DOUBLE_EQ(u.area(), 225);
  EXPECT_FLOAT_EQ(u.score, 0.9f);
  EXPECT_NEAR(IoU(a, b), 25.0 / 175.0, 1e-12);
  EXPECT_DOUBLE_EQ(IoU(a, a), 1.0);
  EXPECT_DOUBLE_EQ(IoU(a, Box(20, 20, 30, 30)), 0.0);
  EXPECT_TRUE(Intersection(a, Box(20, 20, 30, 30)).empty());
}

TEST(RoiTest, ValidateRejectsBadBoxes) {
  EXPECT_NO_THROW(ValidateRois({Box(0, 0, 640, 480)}, 640, 480, "rois.json"));
  EXPECT_THROW(ValidateRois({Box(0, 0, 641, 480)}, 640, 480, "rois.json"), InputError);
  EXPECT_THROW(ValidateRois({Box(-5, 0, 10, 10)}, 640, 480, "rois.json"), InputError);
  EXPECT_THROW(ValidateRois({Box(10, 10, 10, 20)}, 640, 480, "rois.json"), InputError);
  EXPECT_THROW(ValidateRois({Box(0, 0, std::nan(""), 10)}, 640, 480, "rois.json"), InputError);
  try {
    ValidateRois({Box(0, 0, 10, 10), Box(600, 0, 700, 10)}, 640, 480, "boxes.json");
    FAIL();
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("boxes.json"), std::string::npos) << msg;
    EXPECT_NE(msg.find("roi 1"), std::string::npos) << msg;
  }
}

}  // namespace
}  // namespace skysweep
