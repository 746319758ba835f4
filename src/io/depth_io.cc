// Depth map files (PFM, 16-bit PNG, float TIFF) and the colourised depth rendering of the paper's
// figures (red near -> yellow -> green -> cyan -> blue far, the bright middle of "jet" reversed;
// invalid pixels black).
#include "skysweep/io/depth_io.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "opencv_image.h"
#include "opencv_quiet.h"
#include "skysweep/core/error.h"
#include "skysweep/io/image_io.h"

namespace skysweep {
namespace fs = std::filesystem;
namespace {

bool ValidDepth(float d) { return std::isfinite(d) && d > 0; }

float SanitizeDepth(float d) { return std::isfinite(d) ? d : 0.0f; }

void RequireNonEmpty(ImageView<const float> depth, const std::string& path) {
  SKYSWEEP_REQUIRE(!depth.empty()) << path << ": refusing to write an empty depth map";
  SKYSWEEP_REQUIRE(depth.channels == 1)
      << path << ": depth map must have one channel, has " << depth.channels;
}

std::uint32_t ByteSwap32(std::uint32_t v) {
  return ((v & 0xFFu) << 24) | ((v & 0xFF00u) << 8) | ((v >> 8) & 0xFF00u) | (v >> 24);
}

cv::Mat ReadUnchanged(const std::string& path) {
  std::error_code ec;
  SKYSWEEP_REQUIRE(fs::is_regular_file(path, ec)) << path << ": depth file not found";
  ReadImageSize(path, nullptr, nullptr);  // format and declared size, before decoding
  cv::Mat mat;
  std::string cv_error;
  {
    std::unique_ptr<internal::ScopedCerrCapture> quiet;
    if (internal::DecoderMayPrint(path)) quiet = std::make_unique<internal::ScopedCerrCapture>();
    try {
      mat = cv::imread(path, cv::IMREAD_UNCHANGED);
    } catch (const cv::Exception& e) {
      cv_error = e.err;
    }
  }
  SKYSWEEP_REQUIRE(cv_error.empty()) << path << ": cannot decode depth image (" << cv_error << ")";
  SKYSWEEP_REQUIRE(!mat.empty()) << path << ": cannot decode depth image (corrupt or unsupported)";
  return mat;
}

// Jet colour ramp at v in [0, 1] (0 = dark blue, 1 = dark red), RGB.
void Jet(double v, std::uint8_t* rgb) {
  auto ramp = [](double x) {
    return static_cast<std::uint8_t>(std::lround(255.0 * std::clamp(x, 0.0, 1.0)));
  };
  rgb[0] = ramp(1.5 - std::abs(4.0 * v - 3.0));
  rgb[1] = ramp(1.5 - std::abs(4.0 * v - 2.0));
  rgb[2] = ramp(1.5 - std::abs(4.0 * v - 1.0));
}

double Percentile(std::vector<float>& values, double p) {
  SKYSWEEP_CHECK(!values.empty());
  const double pos = std::clamp(p, 0.0, 100.0) / 100.0 * static_cast<double>(values.size() - 1);
  const auto k = static_cast<std::size_t>(std::floor(pos));
  std::nth_element(values.begin(), values.begin() + k, values.end());
  const double lo = values[k];
  if (k + 1 >= values.size()) return lo;
  const double hi = *std::min_element(values.begin() + k + 1, values.end());
  return lo + (pos - k) * (hi - lo);
}

}  // namespace

void WritePfm(const std::string& path, ImageView<const float> depth) {
  RequireNonEmpty(depth, path);
  WriteStreamAtomically(path, [&](std::ostream& out) {
    out << "Pf\n" << depth.width << " " << depth.height << "\n-1.0\n";
    std::vector<float> row(depth.width);
    for (int y = depth.height - 1; y >= 0; --y) {  // PFM stores the bottom row first
      const float* src = depth.Row(y);
      for (int x = 0; x < depth.width; ++x) {
        float v = SanitizeDepth(src[x]);
        if constexpr (std::endian::native == std::endian::big) {
          std::uint32_t u;
          std::memcpy(&u, &v, 4);
          u = ByteSwap32(u);
          std::memcpy(&v, &u, 4);
        }
        row[x] = v;
      }
      out.write(reinterpret_cast<const char*>(row.data()),
                static_cast<std::streamsize>(row.size() * sizeof(float)));
    }
  });
}

ImageF32 ReadPfm(const std::string& path) {
  std::error_code ec;
  SKYSWEEP_REQUIRE(fs::is_regular_file(path, ec)) << path << ": depth file not found";
  std::ifstream in(path, std::ios::binary);
  SKYSWEEP_REQUIRE(in.good()) << path << ": cannot open file";
  std::string magic;
  long long width = 0, height = 0;
  double scale = 0;
  in >> magic;
  SKYSWEEP_REQUIRE(in.good() && (magic == "Pf" || magic == "PF"))
      << path << ": not a PFM file (header must start with Pf or PF)";
  SKYSWEEP_REQUIRE(magic == "Pf") << path << ": colour PFM (PF) is not a depth map; expected Pf";
  in >> width >> height >> scale;
  SKYSWEEP_REQUIRE(in.good() && width > 0 && height > 0 && width < (1 << 20) && height < (1 << 20))
      << path << ": bad PFM header (width, height)";
  SKYSWEEP_REQUIRE(std::isfinite(scale) && scale != 0)
      << path << ": bad PFM header (scale must be non-zero: <0 little-endian, >0 big-endian)";
  const int sep = in.get();  // exactly one white-space byte ends the header
  SKYSWEEP_REQUIRE(sep == '\n' || sep == ' ' || sep == '\r' || sep == '\t')
      << path << ": bad PFM header (no separator before the data)";
  if (sep == '\r' && in.peek() == '\n') in.get();
  const bool file_little = scale < 0;
  const bool swap = file_little != (std::endian::native == std::endian::little);
  const std::size_t n = static_cast<std::size_t>(width) * height;
  // Check the size before allocating: a corrupt header must not trigger a huge allocation.
  const auto header_end = static_cast<std::uintmax_t>(in.tellg());
  const std::uintmax_t file_size = fs::file_size(path, ec);
  const std::uintmax_t got = file_size > header_end ? file_size - header_end : 0;
  SKYSWEEP_REQUIRE(!ec && got >= n * sizeof(float))
      << path << ": truncated PFM: " << got << " of " << n * sizeof(float) << " data bytes ("
      << width << "x" << height << ")";
  std::vector<float> data(n);
  in.read(reinterpret_cast<char*>(data.data()), static_cast<std::streamsize>(n * sizeof(float)));
  SKYSWEEP_REQUIRE(static_cast<std::size_t>(in.gcount()) == n * sizeof(float))
      << path << ": read error in the PFM data";
  ImageF32 depth(static_cast<int>(width), static_cast<int>(height), 1);
  for (long long y = 0; y < height; ++y) {
    const float* src = data.data() + (height - 1 - y) * width;
    float* dst = depth.Row(static_cast<int>(y));
    for (long long x = 0; x < width; ++x) {
      float v = src[x];
      if (swap) {
        std::uint32_t u;
        std::memcpy(&u, &v, 4);
        u = ByteSwap32(u);
        std::memcpy(&v, &u, 4);
      }
      dst[x] = SanitizeDepth(v);
    }
  }
  return depth;
}

void WriteDepthPng16(const std::string& path, ImageView<const float> depth, double scale) {
  RequireNonEmpty(depth, path);
  SKYSWEEP_REQUIRE(std::isfinite(scale) && scale > 0)
      << path << ": depth PNG scale " << scale << " must be positive";
  ImageU16 out(depth.width, depth.height, 1);
  for (int y = 0; y < depth.height; ++y) {
    for (int x = 0; x < depth.width; ++x) {
      const float d = depth(x, y);
      if (!ValidDepth(d)) continue;  // 0 = invalid
      // A valid depth never becomes 0 (invalid): it is stored as at least 1 unit.
      const double v = std::clamp(std::round(d / scale), 1.0, 65535.0);
      out(x, y) = static_cast<std::uint16_t>(v);
    }
  }
  WriteImage16(path, out);
}

ImageF32 ReadDepthPng16(const std::string& path, double scale) {
  SKYSWEEP_REQUIRE(std::isfinite(scale) && scale > 0)
      << path << ": depth PNG scale " << scale << " must be positive";
  cv::Mat mat = ReadUnchanged(path);
  SKYSWEEP_REQUIRE(mat.type() == CV_16UC1)
      << path << ": expected a 16-bit single-channel depth PNG, found "
      << (mat.depth() == CV_8U ? "8-bit" : "another type") << " with " << mat.channels()
      << " channel(s)";
  ImageF32 depth(mat.cols, mat.rows, 1);
  for (int y = 0; y < mat.rows; ++y) {
    const std::uint16_t* src = mat.ptr<std::uint16_t>(y);
    for (int x = 0; x < mat.cols; ++x) depth(x, y) = static_cast<float>(src[x] * scale);
  }
  return depth;
}

void WriteDepthTiff(const std::string& path, ImageView<const float> depth) {
  RequireNonEmpty(depth, path);
  ImageF32 clean(depth.width, depth.height, 1);
  for (int y = 0; y < depth.height; ++y) {
    for (int x = 0; x < depth.width; ++x) clean(x, y) = SanitizeDepth(depth(x, y));
  }
  const cv::Mat mat = AsMat(clean.view());
  WriteFileAtomically(path, [&](const std::string& temp) {
    bool ok = false;
    try {
      ok = cv::imwrite(temp, mat);
    } catch (const cv::Exception& e) {
      SKYSWEEP_FAIL() << path << ": cannot write float TIFF (" << e.err << ")";
    }
    SKYSWEEP_REQUIRE(ok) << path << ": cannot write float TIFF (extension must be .tif/.tiff)";
  });
}

ImageF32 ReadDepthTiff(const std::string& path) {
  cv::Mat mat = ReadUnchanged(path);
  SKYSWEEP_REQUIRE(mat.type() == CV_32FC1)
      << path << ": expected a 32-bit float single-channel TIFF (type " << mat.type() << ")";
  ImageF32 depth = ImageFromMatF32(mat);
  for (int y = 0; y < depth.height(); ++y) {
    float* row = depth.Row(y);
    for (int x = 0; x < depth.width(); ++x) row[x] = SanitizeDepth(row[x]);
  }
  return depth;
}

ImageU8 ColorizeDepth(ImageView<const float> depth, const DepthColorRange& range, double* used_min,
                      double* used_max) {
  SKYSWEEP_REQUIRE(depth.channels == 1)
      << "depth map must have one channel, has " << depth.channels;
  ImageU8 out(depth.width, depth.height, 3);
  double lo = 0, hi = 0;
  bool have_range = false;
  if (range.min_depth && range.max_depth) {
    lo = *range.min_depth;
    hi = *range.max_depth;
    SKYSWEEP_REQUIRE(std::isfinite(lo) && std::isfinite(hi) && hi > lo)
        << "depth colour range [" << lo << ", " << hi << "] is empty or not finite";
    have_range = true;
  } else {
    SKYSWEEP_REQUIRE(range.low_percentile >= 0 && range.high_percentile <= 100 &&
                     range.low_percentile < range.high_percentile)
        << "depth colour percentiles " << range.low_percentile << ", " << range.high_percentile
        << " must satisfy 0 <= low < high <= 100";
    std::vector<float> valid;
    for (int y = 0; y < depth.height; ++y) {
      for (int x = 0; x < depth.width; ++x) {
        if (ValidDepth(depth(x, y))) valid.push_back(depth(x, y));
      }
    }
    if (!valid.empty()) {
      lo = range.min_depth ? *range.min_depth : Percentile(valid, range.low_percentile);
      hi = range.max_depth ? *range.max_depth : Percentile(valid, range.high_percentile);
      have_range = true;
    }
  }
  if (used_min != nullptr) *used_min = lo;
  if (used_max != nullptr) *used_max = hi;
  if (!have_range) return out;  // no valid pixel: all black
  const double span = hi > lo ? hi - lo : 1.0;
  for (int y = 0; y < depth.height; ++y) {
    for (int x = 0; x < depth.width; ++x) {
      const float d = depth(x, y);
      if (!ValidDepth(d)) continue;
      const double t = std::clamp((d - lo) / span, 0.0, 1.0);  // 0 near, 1 far
      // The bright part of jet, [0.125, 0.875]: pure red (near) .. pure blue (far).
      Jet(0.875 - 0.75 * t, &out(x, y, 0));
    }
  }
  return out;
}

void WriteColorizedDepth(const std::string& path, ImageView<const float> depth,
                         const DepthColorRange& range) {
  const ImageU8 rgb = ColorizeDepth(depth, range);
  WriteImage(path, rgb);
}

}  // namespace skysweep
