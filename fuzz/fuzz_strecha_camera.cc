// Strecha et al. camera files (K, distortion, R, C, "W H").
#include "fuzz_util.h"
#include "skysweep/io/strecha.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace skysweep;
  const std::string path = fuzz::WriteInput("camera.txt", data, size);
  fuzz::ExpectOnlyInputErrors([&] { ReadStrechaCamera(path); });
  return 0;
}
