// Gray conversion, resizing and Census of the sweep's images (preprocess.h).
#include "depth/preprocess.h"

#include <opencv2/imgproc.hpp>

#include "depth/stages.h"

namespace skysweep::depth {
namespace {

cv::Mat MatHeader(ImageView<const std::uint8_t> v) {
  return cv::Mat(v.height, v.width, CV_8UC(v.channels), const_cast<std::uint8_t*>(v.data),
                 static_cast<std::size_t>(v.stride));
}

void EnsureSize(int width, int height, ImageU8* image) {
  if (image->width() != width || image->height() != height) image->Reset(width, height);
}

}  // namespace

void ToGrayResized(ImageView<const std::uint8_t> image, int width, int height, ImageU8* out) {
  const cv::Mat src = MatHeader(image);
  cv::Mat gray;
  if (src.channels() == 3) {
    cv::cvtColor(src, gray, cv::COLOR_RGB2GRAY);
  } else if (src.channels() == 4) {
    cv::cvtColor(src, gray, cv::COLOR_RGBA2GRAY);
  } else {
    gray = src;
  }
  EnsureSize(width, height, out);
  cv::Mat dst = MatHeader(out->view());
  if (gray.cols == width && gray.rows == height) {
    gray.copyTo(dst);
  } else {
    const bool shrink = width < gray.cols || height < gray.rows;
    cv::resize(gray, dst, cv::Size(width, height), 0, 0,
               shrink ? cv::INTER_AREA : cv::INTER_LINEAR);
  }
}

void CensusOfGray(const ImageU8& gray, double prefilter_sigma, bool simd, ImageU8* smoothed,
                  Image<std::uint64_t>* census) {
  const ImageU8* src = &gray;
  if (prefilter_sigma > 0) {
    EnsureSize(gray.width(), gray.height(), smoothed);
    cv::Mat out = MatHeader(smoothed->view());
    cv::GaussianBlur(MatHeader(gray.view()), out, cv::Size(0, 0), prefilter_sigma, prefilter_sigma,
                     cv::BORDER_REPLICATE);
    src = smoothed;
  }
  if (census->width() != gray.width() || census->height() != gray.height()) {
    census->Reset(gray.width(), gray.height());
  }
  if (simd) {
    Census(src->view(), census->view(), 1);
  } else {
    CensusReference(src->view(), census->view());
  }
}

}  // namespace skysweep::depth
