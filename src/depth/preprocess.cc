// Gray conversion, resizing and Census of the sweep's images (preprocess.h).
#include "preprocess.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>

#include "stages.h"

namespace skysweep::depth {
namespace {

cv::Mat MatHeader(ImageView<const std::uint8_t> v) {
  return cv::Mat(v.height, v.width, CV_8UC(v.channels), const_cast<std::uint8_t*>(v.data),
                 static_cast<std::size_t>(v.stride));
}

void EnsureSize(int width, int height, ImageU8* image) {
  if (image->width() != width || image->height() != height) image->Reset(width, height);
}

// Rect grown by (gx, gy) and clipped to a w x h image.
cv::Rect Grown(const PixelRect& r, int gx, int gy, int w, int h) {
  const int x0 = std::max(0, r.x0 - gx), y0 = std::max(0, r.y0 - gy);
  return cv::Rect(x0, y0, std::min(w, r.x1 + gx) - x0, std::min(h, r.y1 + gy) - y0);
}

// The Gaussian blur of `gray` (replicated border) over the Census window area of `r`, written into
// `smoothed`. The blur runs on an isolated copy grown by the kernel radius, so every written pixel
// sees the same neighbours as in the whole-image blur (at the image border the copy's replicated
// border is the image's).
void BlurAround(const ImageU8& gray, double sigma, const PixelRect& r, ImageU8* smoothed) {
  const int w = gray.width(), h = gray.height();
  const int radius = (cvRound(sigma * 6 + 1) | 1) / 2 + 1;  // OpenCV's 8-bit kernel size
  const cv::Rect inner = Grown(r, kCensusWidth / 2, kCensusHeight / 2, w, h);
  const cv::Rect outer = Grown(r, kCensusWidth / 2 + radius, kCensusHeight / 2 + radius, w, h);
  const cv::Mat src = MatHeader(gray.view())(outer).clone();
  cv::Mat blurred;
  cv::GaussianBlur(src, blurred, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
  const cv::Rect in_outer(inner.x - outer.x, inner.y - outer.y, inner.width, inner.height);
  cv::Mat dst = MatHeader(smoothed->view())(inner);
  blurred(in_outer).copyTo(dst);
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
  CensusOfGrayInRects(gray, prefilter_sigma, simd, {PixelRect{0, 0, gray.width(), gray.height()}},
                      smoothed, census);
}

void CensusOfGrayInRects(const ImageU8& gray, double prefilter_sigma, bool simd,
                         const std::vector<PixelRect>& rects, ImageU8* smoothed,
                         Image<std::uint64_t>* census) {
  const int w = gray.width(), h = gray.height();
  const ImageU8* src = &gray;
  if (prefilter_sigma > 0) {
    EnsureSize(w, h, smoothed);
    src = smoothed;
  }
  if (census->width() != w || census->height() != h) census->Reset(w, h);
  for (const PixelRect& r : rects) {
    if (r.empty()) continue;
    if (prefilter_sigma > 0) BlurAround(gray, prefilter_sigma, r, smoothed);
    if (simd) {
      Census(src->view(), census->view(), r, 1);
    } else {
      CensusReference(src->view(), census->view(), r);
    }
  }
}

void UpsampledCensusInRects(const ImageU8& gray, double prefilter_sigma, bool simd,
                            const std::vector<PixelRect>& rects, ImageU8* smoothed,
                            ImageU8* upsampled, Image<std::uint64_t>* census) {
  const int w = gray.width(), h = gray.height();
  const ImageU8* src = &gray;
  if (prefilter_sigma > 0) {
    EnsureSize(w, h, smoothed);
    BlurAround(gray, prefilter_sigma, PixelRect{0, 0, w, h}, smoothed);
    src = smoothed;
  }
  EnsureSize(2 * w, 2 * h, upsampled);
  cv::Mat up = MatHeader(upsampled->view());
  cv::resize(MatHeader(src->view()), up, cv::Size(2 * w, 2 * h), 0, 0, cv::INTER_LINEAR);
  if (census->width() != 2 * w || census->height() != 2 * h) census->Reset(2 * w, 2 * h);
  for (const PixelRect& r : rects) {
    if (r.empty()) continue;
    if (simd) {
      Census(upsampled->view(), census->view(), r, 1, 2);
    } else {
      CensusReference(upsampled->view(), census->view(), r, 2);
    }
  }
}

}  // namespace skysweep::depth
