// Box CSVs over image regions (the Inria-style component tables).
#include "fuzz_util.h"
#include "skysweep/detect/datasets.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace skysweep;
  const std::string path = fuzz::WriteInput("boxes.csv", data, size);
  const std::vector<PixelRect> regions = {{0, 0, 500, 500}, {500, 0, 1000, 500}};
  fuzz::ExpectOnlyInputErrors([&] { detect::ReadBoxCsvRegions(path, "image.tif", regions, 50); });
  return 0;
}
