// OBJ city models (one named group per building), with the readers' default limits.
#include "fuzz_util.h"
#include "skysweep/change/city_model.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace skysweep;
  const std::string path = fuzz::WriteInput("city.obj", data, size);
  fuzz::ExpectOnlyInputErrors(
      [&] { change::ReadCityModelObj(path, change::CityTransform{}, change::CityModelLimits{}); });
  return 0;
}
