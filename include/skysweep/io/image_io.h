// Image files <-> skysweep images, and atomic file output.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "skysweep/core/image.h"

namespace skysweep {

// Largest image the readers accept (2^28 = 268 Mpixel, e.g. 16384 x 16384). Files are checked
// by the size their header declares, before decoding allocates anything.
constexpr long long kMaxImagePixels = 1LL << 28;

// Reads an 8-bit PNG, JPEG, TIFF, PNM or BMP image as RGB (3 channels, R,G,B order) or gray.
// Throws InputError naming the file when it is missing, of another format, larger than
// kMaxImagePixels or cannot be decoded.
ImageU8 ReadImageRgb(const std::string& path);
ImageU8 ReadImageGray(const std::string& path);
// The size an image file's header declares (nothing decoded; same formats and pixel limit).
// Either pointer may be nullptr (then only the checks run).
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
