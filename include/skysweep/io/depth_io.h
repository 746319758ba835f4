// Depth map files. Depth is z-depth in metres (see camera.h); invalid = 0 in every format.
//  * PFM: float32, little-endian ("Pf", negative scale), rows stored bottom-to-top as the format
//    demands; non-finite values are written as 0.
//  * 16-bit PNG: value = round(depth / scale), clamped to 65535; scale (metres per unit, default
//    0.001 = millimetres) stored in the file name convention of the caller and in run.json.
//  * float TIFF: 32-bit float, one channel.
#pragma once

#include <optional>
#include <string>

#include "skysweep/core/image.h"

namespace skysweep {

void WritePfm(const std::string& path, ImageView<const float> depth);
ImageF32 ReadPfm(const std::string& path);
void WriteDepthPng16(const std::string& path, ImageView<const float> depth, double scale = 0.001);
ImageF32 ReadDepthPng16(const std::string& path, double scale = 0.001);
void WriteDepthTiff(const std::string& path, ImageView<const float> depth);
ImageF32 ReadDepthTiff(const std::string& path);

// Colour range of a colourised depth map: explicit [min, max] or percentiles of the valid depths.
struct DepthColorRange {
  std::optional<double> min_depth, max_depth;  // metres; both set = fixed range
  double low_percentile = 2.0;                 // used when the range is not fixed
  double high_percentile = 98.0;
};
// Red = near -> blue = far (as the paper's figures), invalid (0 / non-finite) = black. RGB output.
ImageU8 ColorizeDepth(ImageView<const float> depth, const DepthColorRange& range = {},
                      double* used_min = nullptr, double* used_max = nullptr);
void WriteColorizedDepth(const std::string& path, ImageView<const float> depth,
                         const DepthColorRange& range = {});

}  // namespace skysweep
