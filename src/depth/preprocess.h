// Preprocessing of the plane sweep's images: gray at processing scale, and the Census transform
// (9x7, Zabih & Woodfill 1994) of the optionally pre-filtered gray image.
// Deviation from the paper: an optional Gaussian pre-filter before the Census (depth_options.h).
#pragma once

#include <cstdint>
#include <vector>

#include "skysweep/core/image.h"
#include "skysweep/core/roi.h"

namespace skysweep::depth {

// Gray image (RGB / RGBA converted with OpenCV's weights, gray copied) of `image` resized to
// width x height: area interpolation when shrinking, bilinear when enlarging. `out` is reused
// when it already has that size.
void ToGrayResized(ImageView<const std::uint8_t> image, int width, int height, ImageU8* out);

// Census descriptors of `gray` into `census` (resized when needed). With prefilter_sigma > 0 the
// image is first blurred (Gaussian of that sigma, replicated border) into `smoothed`. `simd`
// selects the optimized kernel (bit-identical to the reference).
void CensusOfGray(const ImageU8& gray, double prefilter_sigma, bool simd, ImageU8* smoothed,
                  Image<std::uint64_t>* census);

// The same descriptors, computed only inside `rects` (the footprint the cost stage samples);
// elsewhere `census` (and `smoothed`) keep whatever they held. The pre-filter runs on each rect
// grown by the Census window, reading the image around it, so every descriptor inside a rect
// equals the whole-image one bit for bit. Rects may overlap (computed twice, same values).
void CensusOfGrayInRects(const ImageU8& gray, double prefilter_sigma, bool simd,
                         const std::vector<PixelRect>& rects, ImageU8* smoothed,
                         Image<std::uint64_t>* census);

// Census for 2x sub-pixel matching: `gray` pre-filtered as above (whole image), upsampled 2x by
// bilinear interpolation (pixel centres kept, as Camera::Resized) into `upsampled`, then the
// Census with the window dilated 2x (the same 9x7 source pixels) inside `rects` (pixels of the
// upsampled image).
void UpsampledCensusInRects(const ImageU8& gray, double prefilter_sigma, bool simd,
                            const std::vector<PixelRect>& rects, ImageU8* smoothed,
                            ImageU8* upsampled, Image<std::uint64_t>* census);

}  // namespace skysweep::depth
