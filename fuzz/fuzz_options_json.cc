// Options JSON: the first byte picks the reader (depth options, detector config, training
// options, data set spec, synthetic flight / views / dataset options); the rest is the text.
// Each is read and validated as the CLI does (synth options as `skysweep synth --options`:
// a nlohmann type error there is reported with the file name, so it counts as input error).
#include <nlohmann/json.hpp>

#include "fuzz_util.h"
#include "skysweep/depth/depth_options.h"
#include "skysweep/detect/detector.h"
#include "skysweep/detect/training.h"
#include "skysweep/synth/synth.h"

namespace {

template <typename T>
void ReadSynthOptions(const std::string& text) {
  try {
    nlohmann::json j = nlohmann::json::parse(text);
    if (j.contains("options") && j.contains("mode")) j = j["options"];
    const T o = j.get<T>();
    (void)o.Validate();
  } catch (const nlohmann::json::exception&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace skysweep;
  if (size < 1) return 0;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  fuzz::ExpectOnlyInputErrors([&] {
    switch (data[0] % 7) {
      case 0:
        (void)depth::DepthOptionsFromJsonString(text).Validate();
        break;
      case 1:
        (void)detect::DetectorConfig::FromJson(text, "fuzz.json").Validate();
        break;
      case 2:
        (void)detect::TrainOptions::FromJson(text, "fuzz.json").Validate();
        break;
      case 3:
        (void)detect::DatasetSpecFromJson(text, "fuzz.json").Validate();
        break;
      case 4:
        ReadSynthOptions<synth::FlightOptions>(text);
        break;
      case 5:
        ReadSynthOptions<synth::ViewsOptions>(text);
        break;
      default:
        ReadSynthOptions<synth::DatasetOptions>(text);
        break;
    }
  });
  return 0;
}
