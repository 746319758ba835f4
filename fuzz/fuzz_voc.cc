// Pascal VOC XML annotations.
#include "fuzz_util.h"
#include "skysweep/detect/datasets.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace skysweep;
  const std::string path = fuzz::WriteInput("voc.xml", data, size);
  fuzz::ExpectOnlyInputErrors([&] { detect::ReadVocAnnotation(path, "/images"); });
  return 0;
}
