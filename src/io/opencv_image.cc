// Zero-copy cv::Mat headers over skysweep image views, and deep copies back.
#include "opencv_image.h"

#include "skysweep/core/error.h"

namespace skysweep {
namespace {

template <typename T>
cv::Mat AsMatImpl(ImageView<const T> view, int depth) {
  if (view.empty()) return cv::Mat();
  SKYSWEEP_CHECK(view.channels >= 1 && view.channels <= CV_CN_MAX) << "channels " << view.channels;
  // cv::Mat has no const view; callers must not write through the header.
  return cv::Mat(view.height, view.width, CV_MAKETYPE(depth, view.channels),
                 const_cast<T*>(view.data), static_cast<std::size_t>(view.stride) * sizeof(T));
}

template <typename T>
Image<T> FromMat(const cv::Mat& mat, int depth, const char* what) {
  if (mat.empty()) return Image<T>();
  SKYSWEEP_CHECK(mat.depth() == depth && mat.dims == 2)
      << "cv::Mat of type " << mat.type() << " is not a 2-D " << what << " image";
  Image<T> image(mat.cols, mat.rows, mat.channels());
  const std::size_t row_elems = static_cast<std::size_t>(mat.cols) * mat.channels();
  for (int y = 0; y < mat.rows; ++y) {
    const T* src = mat.ptr<T>(y);
    std::copy(src, src + row_elems, image.Row(y));
  }
  return image;
}

}  // namespace

cv::Mat AsMat(ImageView<const std::uint8_t> view) { return AsMatImpl(view, CV_8U); }
cv::Mat AsMat(ImageView<const float> view) { return AsMatImpl(view, CV_32F); }
cv::Mat AsMat(ImageView<const std::uint16_t> view) { return AsMatImpl(view, CV_16U); }

ImageU8 ImageFromMatU8(const cv::Mat& mat) { return FromMat<std::uint8_t>(mat, CV_8U, "8-bit"); }
ImageF32 ImageFromMatF32(const cv::Mat& mat) { return FromMat<float>(mat, CV_32F, "float"); }

}  // namespace skysweep
