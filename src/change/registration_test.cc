// Registration refinement: a model off by 1 m and 0.5 degrees comes back onto exact measurements.
#include "skysweep/change/registration.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "skysweep/core/error.h"
#include "skysweep/synth/synth.h"
#include "test_boxes.h"

namespace skysweep::change {
namespace {

using test_support::Box;

std::vector<CityBuilding> Buildings() {
  return {Box("a", -40, -10, -20, 10, 12), Box("b", -10, -10, 10, 12, 15),
          Box("c", 20, -8, 42, 10, 18), Box("d", -30, 25, -8, 40, 9), Box("e", 10, 25, 30, 38, 21)};
}

CityModel Placed(const CityTransform& t) {
  std::vector<CityBuilding> b = Buildings();
  for (CityBuilding& x : b)
    for (Vector3d& v : x.vertices) v += t.origin;
  return MakeCityModel(std::move(b), t, "test");
}

TEST(RegistrationTest, RecoversAOneMetreHalfDegreeOffset) {
  CityTransform truth;
  truth.origin = Vector3d(500000, 5400000, 50);
  CityModel world_model = Placed(truth);
  {  // the world also has ground, which the refinement must ignore
    std::vector<CityBuilding> b = Buildings();
    b.push_back(Box("ground", -400, -400, 400, 400, 0, -1));
    for (CityBuilding& x : b)
      for (Vector3d& v : x.vertices) v += truth.origin;
    world_model = MakeCityModel(std::move(b), truth, "world");
  }
  CityTransform wrong = truth;
  wrong.rotation =
      Eigen::AngleAxisd(0.5 * M_PI / 180, Vector3d(0.3, -0.2, 1).normalized()).toRotationMatrix();
  wrong.translation = Vector3d(0.6, -0.7, 0.4);  // 1.0 m
  const CityModel model = Placed(wrong);
  std::vector<BuildingPoint> points;
  for (double az : {0.0, 120.0, 240.0}) {
    const Camera cam = synth::LookAtCamera(480, 360, 60, Vector3d(0, 10, 0), 140, 45, az);
    const ImageF32 depth = RenderModel(world_model, cam).depth;
    KeyFrameMeasurement m;
    m.camera = cam;
    m.depth = depth.view();
    const ModelView view = RenderModel(model, cam);
    const std::vector<BuildingPoint> p = BuildingPointsOfKeyFrame(model, view, m);
    points.insert(points.end(), p.begin(), p.end());
  }
  ASSERT_GT(points.size(), 1000u);
  const RegistrationResult r = RefineRegistration(model, points);
  // The refined transform maps the model's vertices where the true one does.
  double worst = 0;
  for (const CityBuilding& b : Buildings())
    for (const Vector3d& v : b.vertices) {
      const Vector3d file = v + truth.origin;
      worst = std::max(worst, (r.transform.ToSequence(file) - truth.ToSequence(file)).norm());
    }
  EXPECT_LT(worst, 0.05) << "median " << r.median_before_m << " -> " << r.median_after_m;
  EXPECT_LT(r.median_after_m, 0.02);
  EXPECT_GT(r.median_before_m, 0.2);
  EXPECT_NEAR(r.rotation_change_deg, 0.5, 0.02);
  EXPECT_TRUE(r.transform.Validate().empty());
  // The model placed with it.
  const CityModel fixed = WithTransform(model, r.transform);
  EXPECT_LT((fixed.buildings[1].bounds_max - world_model.buildings[1].bounds_max).norm(), 0.05);
}

TEST(RegistrationTest, TooFewPointsIsAnError) {
  const CityModel model = Placed(CityTransform{});
  EXPECT_THROW(RefineRegistration(model, {{0, Vector3d(-30, 0, 12)}}), InputError);
  RegistrationOptions o;
  o.iterations = 0;
  EXPECT_EQ(o.Validate().field, "iterations");
}

}  // namespace
}  // namespace skysweep::change
