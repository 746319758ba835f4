// COCO detection annotations.
#include "fuzz_util.h"
#include "skysweep/detect/datasets.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace skysweep;
  const std::string path = fuzz::WriteInput("coco.json", data, size);
  fuzz::ExpectOnlyInputErrors([&] {
    detect::ReadCocoDataset(path, "/images");
    detect::ReadCocoDataset(path, "/images", {"building"});
  });
  return 0;
}
