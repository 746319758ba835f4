// Image files <-> skysweep images, and atomic file output.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "skysweep/core/image.h"

namespace skysweep {

// Reads an 8-bit image as RGB (3 channels, R,G,B order) or gray. Throws InputError naming the
// file when it is missing or cannot be decoded.
ImageU8 ReadImageRgb(const std::string& path);
ImageU8 ReadImageGray(const std::string& path);
// Size of an image file without decoding all of it where possible.
void ReadImageSize(const std::string& path, int* width, int* height);

// Writes an 8-bit gray/RGB or 16-bit image (format from the extension: .png, .jpg, .tif, ...).
void WriteImage(const std::string& path, ImageView<const std::uint8_t> image);
void WriteImage16(const std::string& path, ImageView<const std::uint16_t> image);

// Atomic output: `write` gets a temporary path in the same folder (same extension); on success
// the file is renamed to `path`, on any exception the temporary is removed and the exception
// rethrown, so `path` is either the complete new file or whatever it was before.
void WriteFileAtomically(const std::string& path,
                         const std::function<void(const std::string& temp_path)>& write);

// Creates `dir` (and parents) when missing; throws InputError when it cannot.
void EnsureDirectory(const std::string& dir);

}  // namespace skysweep
