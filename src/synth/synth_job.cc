// `skysweep synth` as one library call: the mode's options, replaced by an options file when one
// is given, then the mode's writer.
#include <fstream>
#include <nlohmann/json.hpp>

#include "skysweep/core/error.h"
#include "skysweep/synth/synth.h"

namespace skysweep::synth {
namespace {

// Reads a JSON options file: either the options object itself or a scene.json holding it.
template <typename T>
T ReadOptionsFile(const std::string& path) {
  std::ifstream in(path);
  SKYSWEEP_REQUIRE(in.good()) << path << ": cannot open options file";
  try {
    nlohmann::json j;
    in >> j;
    if (j.contains("options") && j.contains("mode")) j = j["options"];
    return j.get<T>();
  } catch (const nlohmann::json::exception& e) {
    SKYSWEEP_FAIL() << path << ": invalid options JSON: " << e.what();
  } catch (const InputError& e) {  // a value out of range
    SKYSWEEP_FAIL() << path << ": invalid options JSON: " << e.what();
  }
  return T();
}

// The options a run uses: the request's, or the file's with the request's shadow switch and
// thread count (neither changes what a scene is; the thread count does not change the files).
template <typename T>
T EffectiveOptions(const T& requested, const SynthRequest& r) {
  T o = r.options_file.empty() ? requested : ReadOptionsFile<T>(r.options_file);
  o.render.shadows = o.render.shadows && !r.no_shadows;
  o.render.num_threads = requested.render.num_threads;
  return o;
}

}  // namespace

void RunSynth(const SynthRequest& r) {
  switch (r.mode) {
    case SynthMode::kViews:
      RunSynthViews(EffectiveOptions(r.views, r), r.seed, r.out_dir);
      break;
    case SynthMode::kFlight:
      RunSynthFlight(EffectiveOptions(r.flight, r), r.seed, r.out_dir);
      break;
    case SynthMode::kDataset:
      RunSynthDataset(EffectiveOptions(r.dataset, r), r.seed, r.out_dir);
      break;
  }
}

}  // namespace skysweep::synth
