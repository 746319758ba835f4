// Image files <-> skysweep images (OpenCV imgcodecs; skysweep keeps R,G,B order, OpenCV B,G,R),
// and atomic output (temporary name in the target folder, then rename). EXIF orientation is
// ignored: cameras refer to the stored pixel grid (as COLMAP). Sizes come from the headers of
// PNG, JPEG, TIFF, PNM and BMP files and are checked against kMaxImagePixels before anything is
// decoded; other formats are refused.
#include "skysweep/io/image_io.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <system_error>
#include <vector>

#include "opencv_image.h"
#include "opencv_quiet.h"
#include "skysweep/core/error.h"

namespace skysweep {
namespace fs = std::filesystem;
namespace {

// True when the file starts with `magic` but its last 4 KB lack `trailer`: a file cut short.
// libjpeg decodes a truncated JPEG "successfully" (grey fill, a warning on stderr; a complete one
// ends with the EOI marker FF D9, possibly followed by a little padding) and libpng prints "Read
// Error" on stderr for a PNG without its IEND chunk; both are refused before decoding.
bool LacksTrailer(const std::string& path, const std::string& magic, const std::string& trailer) {
  std::ifstream in(path, std::ios::binary);
  std::string head(magic.size(), '\0');
  if (!in.read(head.data(), static_cast<std::streamsize>(head.size())) || head != magic)
    return false;
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  const std::streamoff tail = std::min<std::streamoff>(size, 4096);
  std::string bytes(static_cast<std::size_t>(tail), '\0');
  in.seekg(size - tail);
  if (!in.read(bytes.data(), tail)) return false;
  return bytes.find(trailer) == std::string::npos;
}

bool ReadPngSize(const std::string& path, int* w, int* h);
bool ReadJpegSize(const std::string& path, int* w, int* h);
bool ReadTiffSize(const std::string& path, int* w, int* h);
bool ReadPnmSize(const std::string& path, int* w, int* h);
bool ReadBmpSize(const std::string& path, int* w, int* h);

bool StartsWithBytes(const std::string& path, const char* magic, std::size_t n) {
  std::ifstream in(path, std::ios::binary);
  std::string b(n, '\0');
  return static_cast<bool>(in.read(b.data(), static_cast<std::streamsize>(n))) &&
         std::memcmp(b.data(), magic, n) == 0;
}

// The size the header declares, checked against kMaxImagePixels, before any decoder allocates
// for it (a small hostile file can declare gigapixels). Only formats whose header is read here
// are decoded at all: PNG, JPEG, TIFF, PNM (P1-P6) and BMP.
void RequireDeclaredSizeWithinLimit(const std::string& path, int* width, int* height) {
  int w = 0, h = 0;
  const bool known = ReadPngSize(path, &w, &h) || ReadJpegSize(path, &w, &h) ||
                     ReadTiffSize(path, &w, &h) || ReadPnmSize(path, &w, &h) ||
                     ReadBmpSize(path, &w, &h);
  if (!known) {
    SKYSWEEP_REQUIRE(!StartsWithBytes(path, "\xFF\xD8", 2))
        << path << ": cannot decode image (JPEG without a frame header before its scan data)";
    SKYSWEEP_FAIL() << path << ": cannot decode image (not a PNG, JPEG, TIFF, PNM or BMP file)";
  }
  SKYSWEEP_REQUIRE(static_cast<long long>(w) * h <= kMaxImagePixels)
      << path << ": image of " << w << "x" << h << " pixels exceeds the limit of "
      << kMaxImagePixels << " pixels";
  if (width != nullptr) *width = w;
  if (height != nullptr) *height = h;
}

cv::Mat ReadMat(const std::string& path, int flags) {
  std::error_code ec;
  SKYSWEEP_REQUIRE(fs::is_regular_file(path, ec)) << path << ": image file not found";
  // Before decoding, so libjpeg / libpng never get to print their warnings.
  SKYSWEEP_REQUIRE(!LacksTrailer(path, "\xFF\xD8", "\xFF\xD9"))
      << path << ": cannot decode image (truncated JPEG: no end-of-image marker)";
  SKYSWEEP_REQUIRE(!LacksTrailer(path, "\x89PNG\r\n\x1A\n", "IEND"))
      << path << ": cannot decode image (truncated PNG: no IEND chunk)";
  RequireDeclaredSizeWithinLimit(path, nullptr, nullptr);
  cv::Mat mat;
  std::string cv_error;
  {
    std::unique_ptr<internal::ScopedCerrCapture> quiet;
    if (internal::DecoderMayPrint(path)) quiet = std::make_unique<internal::ScopedCerrCapture>();
    try {
      mat = cv::imread(path, flags);
    } catch (const cv::Exception& e) {
      cv_error = e.err;
    }
  }
  SKYSWEEP_REQUIRE(cv_error.empty()) << path << ": cannot decode image (" << cv_error << ")";
  SKYSWEEP_REQUIRE(!mat.empty()) << path << ": cannot decode image (corrupt or unsupported format)";
  return mat;
}

// Encoded in memory, then written as bytes: a failed write names the system's reason.
void WriteMat(const std::string& path, const cv::Mat& mat, const std::vector<int>& params = {}) {
  std::vector<std::uint8_t> bytes;
  bool ok = false;
  try {
    ok = cv::imencode(fs::path(path).extension().string(), mat, bytes, params);
  } catch (const cv::Exception& e) {
    SKYSWEEP_FAIL() << path << ": cannot write image (" << e.err << ")";
  }
  SKYSWEEP_REQUIRE(ok) << path << ": cannot write image (unsupported extension)";
  WriteBytesAtomically(path,
                       std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

// Size from a PNG IHDR chunk; false when the file is not a PNG.
bool ReadPngSize(const std::string& path, int* w, int* h) {
  std::ifstream in(path, std::ios::binary);
  unsigned char b[24];
  if (!in.read(reinterpret_cast<char*>(b), 24)) return false;
  static const unsigned char kSig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  if (std::memcmp(b, kSig, 8) != 0 || std::memcmp(b + 12, "IHDR", 4) != 0) return false;
  const auto be32 = [](const unsigned char* p) {
    return (std::uint32_t(p[0]) << 24) | (std::uint32_t(p[1]) << 16) | (std::uint32_t(p[2]) << 8) |
           p[3];
  };
  const std::uint32_t width = be32(b + 16), height = be32(b + 20);
  SKYSWEEP_REQUIRE(width > 0 && height > 0 && width < (1u << 30) && height < (1u << 30))
      << path << ": corrupt PNG header (size " << width << "x" << height << ")";
  *w = static_cast<int>(width);
  *h = static_cast<int>(height);
  return true;
}

// Size from the first JPEG start-of-frame marker; false when the file is not a JPEG or the
// marker is not found before the scan data (callers then decode).
bool ReadJpegSize(const std::string& path, int* w, int* h) {
  std::ifstream in(path, std::ios::binary);
  auto get = [&]() { return in.get(); };
  if (get() != 0xFF || get() != 0xD8) return false;
  for (;;) {
    int c = get();
    if (c == EOF) return false;
    if (c != 0xFF) return false;  // not at a marker: malformed, let the decoder judge
    int marker;
    do {
      marker = get();
    } while (marker == 0xFF);
    if (marker == EOF) return false;
    if (marker == 0xD8 || marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) continue;
    if (marker == 0xD9 || marker == 0xDA) return false;  // end of image / start of scan
    const int hi = get(), lo = get();
    if (hi == EOF || lo == EOF) return false;
    const int length = (hi << 8) | lo;
    if (length < 2) return false;
    const bool sof =
        (marker >= 0xC0 && marker <= 0xCF) && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    if (sof) {
      unsigned char b[5];
      if (length < 7 || !in.read(reinterpret_cast<char*>(b), 5)) return false;
      const int height = (b[1] << 8) | b[2], width = (b[3] << 8) | b[4];
      if (width <= 0 || height <= 0) return false;
      *w = width;
      *h = height;
      return true;
    }
    in.seekg(length - 2, std::ios::cur);
    if (!in) return false;
  }
}

// Size from the first image file directory of a classic TIFF (tags ImageWidth 256 and
// ImageLength 257); false when the file is not one or the tags are not found (callers decode).
bool ReadTiffSize(const std::string& path, int* w, int* h) {
  std::ifstream in(path, std::ios::binary);
  unsigned char b[8];
  if (!in.read(reinterpret_cast<char*>(b), 8)) return false;
  const bool little = b[0] == 'I' && b[1] == 'I' && b[2] == 42 && b[3] == 0;
  const bool big = b[0] == 'M' && b[1] == 'M' && b[2] == 0 && b[3] == 42;
  if (!little && !big) return false;
  const auto u16 = [&](const unsigned char* p) {
    return little ? std::uint32_t(p[0]) | (std::uint32_t(p[1]) << 8)
                  : (std::uint32_t(p[0]) << 8) | std::uint32_t(p[1]);
  };
  const auto u32 = [&](const unsigned char* p) {
    return little ? u16(p) | (u16(p + 2) << 16) : (u16(p) << 16) | u16(p + 2);
  };
  in.seekg(u32(b + 4));
  unsigned char count_bytes[2];
  if (!in.read(reinterpret_cast<char*>(count_bytes), 2)) return false;
  const std::uint32_t count = u16(count_bytes);
  std::int64_t width = -1, height = -1;
  for (std::uint32_t i = 0; i < count && (width < 0 || height < 0); ++i) {
    unsigned char e[12];
    if (!in.read(reinterpret_cast<char*>(e), 12)) return false;
    const std::uint32_t tag = u16(e), type = u16(e + 2);
    if (tag != 256 && tag != 257) continue;
    // SHORT (3) values sit in the first two bytes of the value field, LONG (4) fill it.
    const std::int64_t value = type == 3 ? u16(e + 8) : type == 4 ? u32(e + 8) : -1;
    if (value < 0) return false;
    (tag == 256 ? width : height) = value;
  }
  if (width < 0 || height < 0) return false;
  SKYSWEEP_REQUIRE(width > 0 && height > 0 && width < (1 << 30) && height < (1 << 30))
      << path << ": corrupt TIFF header (size " << width << "x" << height << ")";
  *w = static_cast<int>(width);
  *h = static_cast<int>(height);
  return true;
}

// Size from a Netpbm header: "P1".."P6", then width, height (and maxval, except for bitmaps) as
// decimal numbers separated by white space and '#' comments. The binary variants (P4-P6) must
// hold the pixel bytes the header declares.
bool ReadPnmSize(const std::string& path, int* w, int* h) {
  std::ifstream in(path, std::ios::binary);
  char magic[2];
  if (!in.read(magic, 2) || magic[0] != 'P' || magic[1] < '1' || magic[1] > '6') return false;
  const auto read_number = [&](const char* what) {
    int c = in.get();
    for (;;) {
      if (c == '#') {
        while (c != EOF && c != '\n') c = in.get();
      } else if (c == ' ' || c == '\t' || c == '\r' || c == '\n') {
        c = in.get();
      } else {
        break;
      }
    }
    SKYSWEEP_REQUIRE(c >= '0' && c <= '9')
        << path << ": corrupt PNM header (" << what << " is not a number)";
    long long n = 0;
    for (; c >= '0' && c <= '9'; c = in.get()) {  // also consumes the one white space after it
      n = n * 10 + (c - '0');
      SKYSWEEP_REQUIRE(n < (1 << 30)) << path << ": corrupt PNM header (" << what << " too large)";
    }
    return n;
  };
  const long long width = read_number("width"), height = read_number("height");
  SKYSWEEP_REQUIRE(width > 0 && height > 0)
      << path << ": corrupt PNM header (size " << width << "x" << height << ")";
  const char kind = magic[1];
  const long long maxval = kind == '1' || kind == '4' ? 1 : read_number("maxval");
  SKYSWEEP_REQUIRE(maxval >= 1 && maxval <= 65535)
      << path << ": corrupt PNM header (maxval " << maxval << ")";
  if (kind >= '4') {
    const long long bytes = kind == '4'
                                ? (width + 7) / 8 * height
                                : width * height * (kind == '6' ? 3 : 1) * (maxval > 255 ? 2 : 1);
    const std::streamoff data_start = in.tellg();
    in.seekg(0, std::ios::end);
    const std::streamoff have = in.tellg() - data_start;
    SKYSWEEP_REQUIRE(data_start >= 0 && have >= bytes)
        << path << ": truncated PNM: " << std::max<std::streamoff>(have, 0) << " of " << bytes
        << " pixel bytes";
  }
  *w = static_cast<int>(width);
  *h = static_cast<int>(height);
  return true;
}

// Size from a BMP info header (OS/2 core header: 16-bit sizes; else signed 32-bit, a negative
// height meaning top-down rows).
bool ReadBmpSize(const std::string& path, int* w, int* h) {
  std::ifstream in(path, std::ios::binary);
  unsigned char b[26];
  if (!in.read(reinterpret_cast<char*>(b), 26) || b[0] != 'B' || b[1] != 'M') return false;
  const auto le32 = [](const unsigned char* p) {
    return std::uint32_t(p[0]) | (std::uint32_t(p[1]) << 8) | (std::uint32_t(p[2]) << 16) |
           (std::uint32_t(p[3]) << 24);
  };
  const std::uint32_t header = le32(b + 14);
  std::int64_t width = 0, height = 0;
  if (header == 12) {
    width = b[18] | (b[19] << 8);
    height = b[20] | (b[21] << 8);
  } else {
    width = static_cast<std::int32_t>(le32(b + 18));
    height = static_cast<std::int32_t>(le32(b + 22));
    if (height < 0) height = -height;
  }
  SKYSWEEP_REQUIRE(width > 0 && height > 0 && width < (1 << 30) && height < (1 << 30))
      << path << ": corrupt BMP header (size " << width << "x" << height << ")";
  *w = static_cast<int>(width);
  *h = static_cast<int>(height);
  return true;
}

}  // namespace

ImageU8 ReadImageRgb(const std::string& path) {
  cv::Mat mat = ReadMat(path, cv::IMREAD_COLOR | cv::IMREAD_IGNORE_ORIENTATION);
  cv::Mat rgb;
  cv::cvtColor(mat, rgb, cv::COLOR_BGR2RGB);
  return ImageFromMatU8(rgb);
}

int JpegReductionFor(int stored_width, int stored_height, int width, int height) {
  for (const int r : {8, 4, 2}) {
    if (stored_width % r == 0 && stored_height % r == 0 && stored_width / r >= width &&
        stored_height / r >= height) {
      return r;
    }
  }
  return 1;
}

ImageU8 ReadImageRgbResized(const std::string& path, int width, int height) {
  int stored_w = 0, stored_h = 0;
  ReadImageSize(path, &stored_w, &stored_h);
  SKYSWEEP_REQUIRE(width > 0 && height > 0 && width <= stored_w && height <= stored_h)
      << path << ": cannot read the " << stored_w << "x" << stored_h << " image at " << width << "x"
      << height << " (only reductions are supported)";
  const bool jpeg = StartsWithBytes(path, "\xFF\xD8", 2);
  const int r = jpeg ? JpegReductionFor(stored_w, stored_h, width, height) : 1;
  int flags = cv::IMREAD_COLOR;
  if (r == 2) flags = cv::IMREAD_REDUCED_COLOR_2;
  if (r == 4) flags = cv::IMREAD_REDUCED_COLOR_4;
  if (r == 8) flags = cv::IMREAD_REDUCED_COLOR_8;
  const cv::Mat decoded = ReadMat(path, flags | cv::IMREAD_IGNORE_ORIENTATION);
  SKYSWEEP_REQUIRE(decoded.cols == stored_w / r && decoded.rows == stored_h / r)
      << path << ": decoder returned " << decoded.cols << "x" << decoded.rows << " instead of "
      << stored_w / r << "x" << stored_h / r;
  cv::Mat resized;
  if (decoded.cols == width && decoded.rows == height) {
    resized = decoded;
  } else {
    cv::resize(decoded, resized, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  }
  cv::Mat rgb;
  cv::cvtColor(resized, rgb, cv::COLOR_BGR2RGB);
  return ImageFromMatU8(rgb);
}

ImageU8 ResizeImageArea(ImageView<const std::uint8_t> image, int width, int height, bool rgb) {
  SKYSWEEP_REQUIRE(width > 0 && height > 0 && !image.empty())
      << "cannot resize a " << image.width << "x" << image.height << " image to " << width << "x"
      << height;
  cv::Mat out;
  if (image.width == width && image.height == height) {
    out = AsMat(image).clone();
  } else {
    cv::resize(AsMat(image), out, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  }
  if (rgb && out.channels() == 1) cv::cvtColor(out, out, cv::COLOR_GRAY2RGB);
  return ImageFromMatU8(out);
}

ImageU8 ReadImageGray(const std::string& path) {
  return ImageFromMatU8(ReadMat(path, cv::IMREAD_GRAYSCALE | cv::IMREAD_IGNORE_ORIENTATION));
}

void ReadImageSize(const std::string& path, int* width, int* height) {
  std::error_code ec;
  SKYSWEEP_REQUIRE(fs::is_regular_file(path, ec)) << path << ": image file not found";
  RequireDeclaredSizeWithinLimit(path, width, height);
}

void WriteImage(const std::string& path, ImageView<const std::uint8_t> image,
                const ImageWriteOptions& options) {
  SKYSWEEP_CHECK(options.png_compression >= 0 && options.png_compression <= 9)
      << "png_compression " << options.png_compression;
  SKYSWEEP_CHECK(options.jpeg_quality >= 1 && options.jpeg_quality <= 100)
      << "jpeg_quality " << options.jpeg_quality;
  SKYSWEEP_REQUIRE(!image.empty()) << path << ": refusing to write an empty image";
  SKYSWEEP_REQUIRE(image.channels == 1 || image.channels == 3 || image.channels == 4)
      << path << ": cannot write an image with " << image.channels << " channels";
  cv::Mat mat = AsMat(image);
  cv::Mat out;
  if (image.channels == 3) {
    cv::cvtColor(mat, out, cv::COLOR_RGB2BGR);
  } else if (image.channels == 4) {
    cv::cvtColor(mat, out, cv::COLOR_RGBA2BGRA);
  } else {
    out = mat;
  }
  WriteMat(path, out,
           {cv::IMWRITE_PNG_COMPRESSION, options.png_compression, cv::IMWRITE_JPEG_QUALITY,
            options.jpeg_quality});
}

void WriteImage16(const std::string& path, ImageView<const std::uint16_t> image) {
  SKYSWEEP_REQUIRE(!image.empty()) << path << ": refusing to write an empty image";
  SKYSWEEP_REQUIRE(image.channels == 1 || image.channels == 3)
      << path << ": cannot write a 16-bit image with " << image.channels << " channels";
  cv::Mat mat = AsMat(image);
  cv::Mat out;
  if (image.channels == 3) {
    cv::cvtColor(mat, out, cv::COLOR_RGB2BGR);
  } else {
    out = mat;
  }
  WriteMat(path, out);
}

std::string ReadFileToString(const std::string& path, const std::string& what) {
  std::error_code ec;
  SKYSWEEP_REQUIRE(fs::is_regular_file(path, ec)) << path << ": " << what << " not found";
  std::ifstream in(path, std::ios::binary);
  SKYSWEEP_REQUIRE(in.good()) << path << ": cannot open " << what;
  // One allocation of the size the file has when opened, then whatever it grew by since.
  const std::uintmax_t size = fs::file_size(path, ec);
  std::string bytes(ec ? 0 : static_cast<std::size_t>(size), '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  bytes.resize(static_cast<std::size_t>(in.gcount()));
  char chunk[1 << 16];
  while (in.read(chunk, sizeof(chunk)) || in.gcount() > 0) {
    bytes.append(chunk, static_cast<std::size_t>(in.gcount()));
  }
  SKYSWEEP_REQUIRE(!in.bad()) << path << ": read error";
  return bytes;
}

void WriteFileAtomically(const std::string& path,
                         const std::function<void(const std::string& temp_path)>& write) {
  static std::atomic<unsigned> counter{0};
  const fs::path target(path);
  SKYSWEEP_REQUIRE(!target.filename().empty()) << path << ": output path names no file";
  const fs::path parent = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  SKYSWEEP_REQUIRE(fs::is_directory(parent, ec))
      << path << ": output folder " << parent.string() << " does not exist";
  // Same folder (rename stays on one file system), same extension (encoders pick the format by it).
  const auto stamp = std::chrono::steady_clock::now().time_since_epoch().count();
  std::ostringstream temp_name;
  temp_name << '.' << target.stem().string() << ".tmp" << stamp % 1000000007 << '_'
            << counter.fetch_add(1) << target.extension().string();
  const fs::path temp = parent / temp_name.str();
  try {
    write(temp.string());
    SKYSWEEP_REQUIRE(fs::is_regular_file(temp, ec)) << path << ": writer produced no file";
    fs::rename(temp, target, ec);
    SKYSWEEP_REQUIRE(!ec) << path << ": cannot rename temporary file into place (" << ec.message()
                          << ")";
  } catch (...) {
    std::error_code ignore;
    fs::remove(temp, ignore);
    throw;
  }
}

namespace {

[[noreturn]] void FailWrite(const std::string& path, int error) {
  SKYSWEEP_FAIL() << path << ": cannot write ("
                  << (error != 0 ? std::strerror(error) : "write failed") << ")";
}

}  // namespace

void WriteStreamAtomically(const std::string& path,
                           const std::function<void(std::ostream&)>& write) {
  WriteFileAtomically(path, [&](const std::string& temp) {
    errno = 0;
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    if (!out) FailWrite(path, errno);
    write(out);
    out.flush();
    if (!out) FailWrite(path, errno);
    out.close();
    if (!out) FailWrite(path, errno);
  });
}

void WriteBytesAtomically(const std::string& path, std::string_view bytes) {
  WriteStreamAtomically(path, [&](std::ostream& out) {
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  });
}

namespace {
// `sync` (fsync or syncfs) on `path` opened read-only; InputError naming the path on failure.
void SyncPath(const std::string& path, int (*sync)(int)) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  SKYSWEEP_REQUIRE(fd >= 0) << path << ": cannot sync to disk (" << std::strerror(errno) << ")";
  const int rc = sync(fd);
  const int error = errno;
  ::close(fd);
  SKYSWEEP_REQUIRE(rc == 0) << path << ": cannot sync to disk (" << std::strerror(error) << ")";
}
}  // namespace

void SyncToDisk(const std::string& path) { SyncPath(path, ::fsync); }

void SyncFileSystemToDisk(const std::string& path) { SyncPath(path, ::syncfs); }

void EnsureDirectory(const std::string& dir) {
  SKYSWEEP_REQUIRE(!dir.empty()) << "output folder name is empty";
  std::error_code ec;
  if (fs::is_directory(dir, ec)) return;
  SKYSWEEP_REQUIRE(!fs::exists(dir, ec)) << dir << ": exists and is not a folder";
  fs::create_directories(dir, ec);
  SKYSWEEP_REQUIRE(!ec && fs::is_directory(dir))
      << dir << ": cannot create folder (" << ec.message() << ")";
}

}  // namespace skysweep
