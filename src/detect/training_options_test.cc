// The JSON of the training options and of the parts they hold (the model's DetectorConfig, the
// dataset specs): numbers are range-checked before conversion, errors name the source and field.
#include <gtest/gtest.h>

#include "skysweep/detect/detector.h"
#include "skysweep/detect/training.h"
#include "test_util.h"

namespace skysweep::detect {
namespace {
using ::skysweep::testing::InputErrorOf;

TEST(TrainingOptionsTest, JsonIntegersAndFloatsAreRangeCheckedBeforeConversion) {
  EXPECT_EQ(InputErrorOf([] { DetectorConfig::FromJson(R"({"pool_size": 1e300})", "cfg.json"); }),
            "cfg.json: pool_size: 1e+300 is not an integer in -2147483648..2147483647");
  EXPECT_EQ(InputErrorOf([] {
              DetectorConfig::FromJson(R"({"box_weights": [1, 1, 1e300, 1]})", "cfg.json");
            }),
            "cfg.json: box_weights: 1e+300 is not a finite float");
  EXPECT_EQ(InputErrorOf([] { TrainOptions::FromJson(R"({"seed": -3})", "t.json"); }),
            "t.json: seed: -3 must not be negative");
  EXPECT_EQ(InputErrorOf([] { DatasetSpecFromJson(R"({"tile": [1e20, 5]})", "d.json"); }),
            "d.json: tile: 1e+20 is not an integer in -2147483648..2147483647");
}

}  // namespace
}  // namespace skysweep::detect
