// Typed image containers that cross module APIs.
//
// Layout: row-major, channels interleaved; `stride` is the distance between the starts of two
// rows counted in elements of T (not bytes), stride >= width * channels. Pixel (x, y) is column
// x, row y; its centre lies at continuous coordinate (x + 0.5, y + 0.5) (see camera.h).
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "skysweep/core/error.h"

namespace skysweep {

// Non-owning view of an image; cheap to copy.
template <typename T>
struct ImageView {
  T* data = nullptr;
  int width = 0;
  int height = 0;
  int channels = 1;
  std::ptrdiff_t stride = 0;  // elements of T between row starts

  ImageView() = default;
  ImageView(T* data, int width, int height, int channels, std::ptrdiff_t stride)
      : data(data), width(width), height(height), channels(channels), stride(stride) {}
  // Implicit view-of-const from view-of-mutable.
  template <typename U>
  ImageView(const ImageView<U>& other)  // NOLINT(runtime/explicit)
      : data(other.data),
        width(other.width),
        height(other.height),
        channels(other.channels),
        stride(other.stride) {}

  bool empty() const { return data == nullptr || width <= 0 || height <= 0; }
  T* Row(int y) const { return data + static_cast<std::ptrdiff_t>(y) * stride; }
  T& operator()(int x, int y, int c = 0) const { return Row(y)[x * channels + c]; }
};

// Owning image with the same layout as ImageView (stride may include padding).
template <typename T>
class Image {
 public:
  Image() = default;
  // Allocates width x height x channels elements, zero-initialised. `stride` 0 = packed.
  Image(int width, int height, int channels = 1, std::ptrdiff_t stride = 0) {
    Reset(width, height, channels, stride);
  }

  void Reset(int width, int height, int channels = 1, std::ptrdiff_t stride = 0) {
    SKYSWEEP_CHECK(width >= 0 && height >= 0 && channels >= 1)
        << "image size " << width << "x" << height << "x" << channels;
    if (stride == 0) stride = static_cast<std::ptrdiff_t>(width) * channels;
    SKYSWEEP_CHECK(stride >= static_cast<std::ptrdiff_t>(width) * channels) << "stride too small";
    width_ = width;
    height_ = height;
    channels_ = channels;
    stride_ = stride;
    data_.assign(static_cast<std::size_t>(stride) * height, T{});
  }

  int width() const { return width_; }
  int height() const { return height_; }
  int channels() const { return channels_; }
  std::ptrdiff_t stride() const { return stride_; }
  bool empty() const { return width_ == 0 || height_ == 0; }
  T* data() { return data_.data(); }
  const T* data() const { return data_.data(); }
  T* Row(int y) { return data_.data() + static_cast<std::ptrdiff_t>(y) * stride_; }
  const T* Row(int y) const { return data_.data() + static_cast<std::ptrdiff_t>(y) * stride_; }
  T& operator()(int x, int y, int c = 0) { return Row(y)[x * channels_ + c]; }
  const T& operator()(int x, int y, int c = 0) const { return Row(y)[x * channels_ + c]; }
  void Fill(T value) { std::fill(data_.begin(), data_.end(), value); }

  ImageView<T> view() { return {data_.data(), width_, height_, channels_, stride_}; }
  ImageView<const T> view() const { return {data_.data(), width_, height_, channels_, stride_}; }
  operator ImageView<T>() { return view(); }              // NOLINT(runtime/explicit)
  operator ImageView<const T>() const { return view(); }  // NOLINT(runtime/explicit)

 private:
  int width_ = 0;
  int height_ = 0;
  int channels_ = 1;
  std::ptrdiff_t stride_ = 0;
  std::vector<T> data_;
};

using ImageU8 = Image<std::uint8_t>;  // gray (1 channel) or RGB (3 channels, R,G,B order)
using ImageU16 = Image<std::uint16_t>;
using ImageF32 = Image<float>;  // depth maps: metres, invalid = 0

}  // namespace skysweep
