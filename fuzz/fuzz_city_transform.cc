// transform.json (the city model's similarity to the sequence frame).
#include "fuzz_util.h"
#include "skysweep/change/city_model.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace skysweep;
  const std::string path = fuzz::WriteInput("transform.json", data, size);
  fuzz::ExpectOnlyInputErrors([&] { change::ReadCityTransform(path); });
  return 0;
}
