// PFM depth maps.
#include "fuzz_util.h"
#include "skysweep/io/depth_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace skysweep;
  const std::string path = fuzz::WriteInput("depth.pfm", data, size);
  fuzz::ExpectOnlyInputErrors([&] { ReadPfm(path); });
  return 0;
}
