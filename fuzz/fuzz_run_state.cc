// The carried state of `skysweep run --resume` (OUT/.skysweep/state-N.bin): the RoI tracker's
// part and the change fusion's part (for a two-building city model), each read as the run reads
// it; a part that loads is saved and loaded again.
#include <string_view>

#include "../src/pipeline/roi_tracker.h"
#include "fuzz_util.h"
#include "skysweep/change/change.h"
#include "skysweep/core/state_bytes.h"

namespace {

skysweep::change::CityModel TwoBuildings() {
  using namespace skysweep::change;
  std::vector<CityBuilding> buildings(2);
  for (int i = 0; i < 2; ++i) {
    buildings[i].id = "b" + std::to_string(i);
    buildings[i].vertices = {Vector3d(10 * i, 0, 0), Vector3d(10 * i + 5, 0, 0),
                             Vector3d(10 * i, 5, 8)};
    buildings[i].triangles = {Eigen::Vector3i(0, 1, 2)};
  }
  return MakeCityModel(std::move(buildings), CityTransform{}, "fuzz");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace skysweep;
  static const change::CityModel model = TwoBuildings();
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  fuzz::ExpectOnlyInputErrors([&] {
    StateReader r(bytes, "state");
    std::string tracker_state, fusion_state;
    r.GetString(&tracker_state);
    r.GetString(&fusion_state);
    pipeline::RoiTracker tracker(pipeline::RoiTrackerOptions{});
    change::ChangeFusion fusion(model, change::ChangeOptions{});
    // What a reader took, saved again, must read back.
    const auto reread = [](auto&& load) {
      try {
        load();
      } catch (const InputError&) {
        __builtin_trap();
      }
    };
    fuzz::ExpectOnlyInputErrors([&] {
      tracker.LoadState(tracker_state, "state");
      pipeline::RoiTracker again(pipeline::RoiTrackerOptions{});
      reread([&] { again.LoadState(tracker.SaveState(), "saved"); });
    });
    fusion.LoadState(fusion_state, "state");
    change::ChangeFusion again(model, change::ChangeOptions{});
    reread([&] { again.LoadState(fusion.SaveState(), "saved"); });
    (void)again.Result();
  });
  return 0;
}
