// LSD line segment detector (von Gioi, Jakubowicz, Morel, Randall, "LSD: a line segment detector",
// IPOL 2012) with the semantics of OpenCV's cv::LineSegmentDetector in its default mode
// (LSD_REFINE_STD, scale 0.8, sigma_scale 0.6, quant 2, ang_th 22.5, density_th 0.7, 1024 bins):
// Gaussian down-sampling, level-line angles, region growing from the strongest gradients,
// rectangle approximation and the density refinement, no NFA validation (OpenCV validates only
// with LSD_REFINE_ADV).
//
// The difference is the seed order. OpenCV std::sort()s every pixel by its gradient bin (half of
// its run time at 960x540); here the pixels with a defined angle are counting-sorted by bin
// (stable: raster order within a bin, the pseudo-ordering of the original lsd.c). The segments
// then differ only where two regions compete for a pixel. SeedOrder::kOpenCv reproduces OpenCV's
// order (the same std::sort over the same sequence) and with it OpenCV's segments: the tests'
// oracle (line_segments_test.cc).
#pragma once

#include <cstdint>
#include <vector>

#include "skysweep/core/image.h"

namespace skysweep::depth {

struct LineSegment {
  float x1, y1, x2, y2;  // end points, pixel-index frame of the input (centre of pixel i at i)
};

enum class SeedOrder {
  kBinned,  // counting sort by gradient bin, raster order within a bin (the default)
  kOpenCv,  // std::sort over all pixels by bin, as cv::LineSegmentDetector (tests only)
};

// The segments of a 1-channel image, in detection order. Thread-safe (no shared state).
std::vector<LineSegment> DetectLineSegments(ImageView<const std::uint8_t> gray,
                                            SeedOrder order = SeedOrder::kBinned);

}  // namespace skysweep::depth
