// The LSD line mask of the adaptive SGM penalty (Ruf et al. 2018, Sec. 3.2): line segments of the
// reference image (von Gioi et al., LSD: line_segments.h, OpenCV's LSD_REFINE_STD with a
// linear-time seed order) rasterised into a mask on which SGM uses P1 instead of P2, so depth may
// jump along building edges.
// Deviation: computed per SGM domain (on the domain grown by a margin), not on the whole image.
#pragma once

#include <cstdint>
#include <vector>

#include "skysweep/core/image.h"
#include "skysweep/core/roi.h"

namespace skysweep::depth {

// Pixels of context around `rect` that LSD sees, so segments crossing the rect's border are found.
constexpr int kLineMaskMargin = 8;

// Sets `mask` to rect.width() x rect.height() bytes (row-major): 255 on the segments of `gray`
// (1 channel) found inside `rect` grown by kLineMaskMargin (clipped to the image), 0 elsewhere.
// Segments shorter than `min_length` pixels are ignored; the others are drawn `line_width` pixels
// wide (8-connected). Thread-safe.
void LineMask(ImageView<const std::uint8_t> gray, const PixelRect& rect, double min_length,
              int line_width, std::vector<std::uint8_t>* mask);

}  // namespace skysweep::depth
