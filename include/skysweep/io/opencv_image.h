// Zero-copy bridges between skysweep image views and cv::Mat (for modules that use OpenCV).
#pragma once

#include <opencv2/core.hpp>

#include "skysweep/core/image.h"

namespace skysweep {

// cv::Mat header over the view's memory (no copy). RGB stays R,G,B order.
cv::Mat AsMat(ImageView<const std::uint8_t> view);
cv::Mat AsMat(ImageView<const float> view);
cv::Mat AsMat(ImageView<const std::uint16_t> view);
// Deep copies.
ImageU8 ImageFromMatU8(const cv::Mat& mat);
ImageF32 ImageFromMatF32(const cv::Mat& mat);

}  // namespace skysweep
