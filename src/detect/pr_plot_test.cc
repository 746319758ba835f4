// The PR-curve plot (DrawPrCurves): each curve drawn in its colour at its precision.
#include <gtest/gtest.h>

#include <cstdlib>

#include "skysweep/core/error.h"
#include "skysweep/core/image.h"
#include "skysweep/detect/detection_eval.h"
#include "skysweep/detect/training.h"

namespace skysweep::detect {
namespace {

TEST(PrPlotTest, PrCurvesPlotDrawsEachCurveInItsColour) {
  PrecisionRecall high, low;
  for (int i = 1; i <= 20; ++i) {
    high.recall.push_back(i / 20.0);
    high.precision.push_back(0.95);
    high.score.push_back(1.0f - i / 40.0f);
    low.recall.push_back(i / 40.0);
    low.precision.push_back(0.3);
    low.score.push_back(1.0f - i / 40.0f);
  }
  const ImageU8 plot = DrawPrCurves({{"high", high}, {"low", low}}, "two", 640, 480);
  ASSERT_EQ(plot.width(), 640);
  // Curve pixels at recall 0.25: red near precision 0.95, blue near 0.3 (the axes of pr_plot.cc).
  auto near_colour = [&](double recall, double precision, int r, int g, int b) {
    const int x = 60 + static_cast<int>(recall * 560 + 0.5),
              y = 40 + static_cast<int>((1 - precision) * 390 + 0.5);
    for (int dy = -2; dy <= 2; ++dy)
      if (std::abs(plot(x, y + dy, 0) - r) < 40 && std::abs(plot(x, y + dy, 1) - g) < 40 &&
          std::abs(plot(x, y + dy, 2) - b) < 40)
        return true;
    return false;
  };
  EXPECT_TRUE(near_colour(0.25, 0.95, 200, 40, 40));
  EXPECT_TRUE(near_colour(0.25, 0.3, 40, 80, 200));
  EXPECT_FALSE(near_colour(0.25, 0.6, 200, 40, 40));
  EXPECT_THROW(DrawPrCurves({}, "none"), InputError);
}

}  // namespace
}  // namespace skysweep::detect
