// Cityscapes gtFine polygon files.
#include "fuzz_util.h"
#include "skysweep/detect/datasets.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace skysweep;
  const std::string path = fuzz::WriteInput("city_gtFine_polygons.json", data, size);
  fuzz::ExpectOnlyInputErrors([&] { detect::ReadCityscapesPolygons(path, "/images/city.png"); });
  return 0;
}
