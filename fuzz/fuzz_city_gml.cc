// CityGML city models: the reader's scan (encoding, DTD, nesting, buildings) and libcitygml's
// parse of what passes it, with the readers' default limits.
#include "fuzz_util.h"
#include "skysweep/change/city_model.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace skysweep;
  const std::string path = fuzz::WriteInput("city.gml", data, size);
  fuzz::ExpectOnlyInputErrors([&] {
    change::ReadCityModelCityGml(path, change::CityTransform{}, change::CityModelLimits{});
  });
  return 0;
}
