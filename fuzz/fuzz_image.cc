// Image files (PNG, JPEG, TIFF, PNM, BMP; the format comes from the content): the header size
// path (ReadImageSize) and full decoding of what passes it (ReadImageRgb).
#include "fuzz_util.h"
#include "skysweep/io/image_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace skysweep;
  const std::string path = fuzz::WriteInput("image.img", data, size);
  fuzz::ExpectOnlyInputErrors([&] {
    int w = 0, h = 0;
    ReadImageSize(path, &w, &h);
    const ImageU8 img = ReadImageRgb(path);
    // The decoded image is the one the header declared.
    if (img.width() != w || img.height() != h) __builtin_trap();
  });
  return 0;
}
