// RoI lists (JSON), as read by `skysweep depth --rois` and the pipeline's RoI folder.
#include "fuzz_util.h"
#include "skysweep/io/roi_json.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace skysweep;
  const std::string text(reinterpret_cast<const char*>(data), size);
  fuzz::ExpectOnlyInputErrors([&] { RoiListFromJsonString(text, "fuzz.json"); });
  return 0;
}
