// Zero-copy bridges between skysweep image views and cv::Mat (for modules that use OpenCV).
#pragma once

#include <opencv2/core.hpp>
#include <type_traits>

#include "skysweep/core/image.h"

namespace skysweep {

// cv::Mat header over the view's memory (no copy). RGB stays R,G,B order.
cv::Mat AsMat(ImageView<const std::uint8_t> view);
cv::Mat AsMat(ImageView<const float> view);
cv::Mat AsMat(ImageView<const std::uint16_t> view);
// Mutable views and owning images (the core view's converting constructor would otherwise make
// these calls ambiguous between the three overloads above).
template <typename T>
requires(!std::is_const_v<T>) cv::Mat AsMat(ImageView<T> view) {
  return AsMat(ImageView<const T>(view));
}
template <typename T>
cv::Mat AsMat(const Image<T>& image) {
  return AsMat(image.view());
}
// Deep copies.
ImageU8 ImageFromMatU8(const cv::Mat& mat);
ImageF32 ImageFromMatF32(const cv::Mat& mat);

}  // namespace skysweep
