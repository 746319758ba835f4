// End to end: `synth flight` of 7 frames at 640x360 into a complete folder,
// well within a minute on 2 cores (enforced by the ctest TIMEOUT of this test, not by a clock).
#include <gtest/gtest.h>

#include <filesystem>

#include "skysweep/core/timer.h"
#include "skysweep/io/depth_io.h"
#include "skysweep/io/sparse_model.h"
#include "skysweep/synth/synth.h"

namespace skysweep::synth {
namespace {

TEST(SynthFlightTest, SevenFramesAt640x360MakeACompleteFolder) {
  namespace fs = std::filesystem;
  const fs::path out = fs::path(SKYSWEEP_BINARY_DIR) / "synth_flight_test_out";
  fs::remove_all(out);
  FlightOptions o;  // defaults: 7 frames, 640x360
  ASSERT_EQ(o.frames, 7);
  ASSERT_EQ(o.width, 640);
  ASSERT_EQ(o.height, 360);
  o.render.num_threads = 2;
  Timer timer;
  RunSynthFlight(o, 1, out.string());
  std::printf("synth flight 7 x 640x360 (2 threads): %.2f s\n", timer.ElapsedSeconds());
  const SparseModel model = ReadSparseModel((out / "sparse").string());
  ASSERT_EQ(model.images.size(), 7u);
  for (int k = 0; k < 7; ++k) {
    char name[16];
    std::snprintf(name, sizeof(name), "%06d", k);
    EXPECT_TRUE(fs::exists(out / "images" / (std::string(name) + ".png")));
    EXPECT_TRUE(fs::exists(out / "masks" / (std::string(name) + ".png")));
    const ImageF32 d = ReadPfm((out / "depth" / (std::string(name) + ".pfm")).string());
    EXPECT_EQ(d.width(), 640);
  }
  // Consecutive baselines suit five-image bundles: a few % of the viewing distance.
  const Camera c0 = model.CameraOf(model.ImageIdsInNameOrder()[0]);
  const Camera c1 = model.CameraOf(model.ImageIdsInNameOrder()[1]);
  const double view_dist = o.altitude_m / std::cos(o.off_nadir_deg * M_PI / 180);
  const double ratio = (c1.C() - c0.C()).norm() / view_dist;
  EXPECT_GT(ratio, 0.01);
  EXPECT_LT(ratio, 0.08);
  fs::remove_all(out);
}

}  // namespace
}  // namespace skysweep::synth
