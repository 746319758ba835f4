// Image files <-> skysweep images, and atomic file output.
#pragma once

#include <cstdint>
#include <functional>
#include <ostream>
#include <string>
#include <string_view>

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

// The RGB image of `path` resized to width x height (at most the stored size) by pixel-area
// averaging, so that pixel (i, j) of the result covers the stored pixels [i sx, (i + 1) sx) x
// [j sy, (j + 1) sy) with sx = stored width / width (the convention of core/camera.h: the
// camera of the result is the stored camera's Resized(width, height)). A JPEG whose stored size
// is divisible by 2, 4 or 8 and at least that many times the target is decoded at that reduction
// by libjpeg's DCT scaling (each output pixel the low-pass of its r x r block, aligned with the
// same pixel grid) and only the rest is done by the area resize: 12 MP frames decode several
// times faster and never exist at full size. Same errors as ReadImageRgb.
ImageU8 ReadImageRgbResized(const std::string& path, int width, int height);
// The DCT reduction (1, 2, 4 or 8) ReadImageRgbResized uses for a stored_width x stored_height
// JPEG read at width x height.
int JpegReductionFor(int stored_width, int stored_height, int width, int height);
// `image` (1 or 3 channels) resized to width x height by pixel-area averaging (a copy when the
// size is the same); with `rgb`, a gray image comes back as three equal channels.
ImageU8 ResizeImageArea(ImageView<const std::uint8_t> image, int width, int height,
                        bool rgb = false);

// Encoder settings of WriteImage. PNG is lossless at every level; a lower level is faster and
// larger (zlib level 1 = fastest, 9 = smallest).
struct ImageWriteOptions {
  int png_compression = 1;  // zlib level, [0, 9]
  int jpeg_quality = 95;    // [1, 100]
};

// Writes an 8-bit gray/RGB or 16-bit image (format from the extension: .png, .jpg, .tif, ...).
void WriteImage(const std::string& path, ImageView<const std::uint8_t> image,
                const ImageWriteOptions& options = {});
void WriteImage16(const std::string& path, ImageView<const std::uint16_t> image);

// Atomic output: `write` gets a temporary path in the same folder (same extension); on success
// the file is renamed to `path`, on any exception the temporary is removed and the exception
// rethrown, so `path` is either the complete new file or whatever it was before.
void WriteFileAtomically(const std::string& path,
                         const std::function<void(const std::string& temp_path)>& write);

// Atomic output through a stream: `write` fills a binary stream on a temporary file, which is
// then checked, closed and renamed to `path`. Any failed write (a full disk, a file size limit,
// an I/O error) throws InputError "<path>: cannot write (<the system's reason>)" and leaves
// `path` as it was.
void WriteStreamAtomically(const std::string& path,
                           const std::function<void(std::ostream&)>& write);
// The same for bytes already in memory.
void WriteBytesAtomically(const std::string& path, std::string_view bytes);

// Forces a file or folder (its entries: renames, new files) to the disk (fsync); InputError
// "<path>: cannot sync to disk (<reason>)" when the system reports a failure.
void SyncToDisk(const std::string& path);
// Forces everything written to the file system that holds `path` (files, folder entries,
// renames) to the disk in one flush (syncfs): a batch of files costs one flush instead of an fsync
// each. Same error as SyncToDisk.
void SyncFileSystemToDisk(const std::string& path);

// The whole file as bytes. InputError "<path>: <what> not found" when it is not a
// regular file, "<path>: cannot open <what>" / "<path>: read error" otherwise.
std::string ReadFileToString(const std::string& path, const std::string& what = "file");

// Creates `dir` (and parents) when missing; throws InputError when it cannot.
void EnsureDirectory(const std::string& dir);

}  // namespace skysweep
