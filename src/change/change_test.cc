// Change detection: the model rendering (against the ray-plane depth), the labels of each kind on
// measurements rendered from an edited model, the fusion over key-frames, the RoIs and options.
#include "skysweep/change/change.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "skysweep/core/error.h"
#include "skysweep/synth/synth.h"
#include "test_boxes.h"

namespace skysweep::change {
namespace {

using test_support::Box;

// An oblique camera 120 m south of and 90 m above the point (0, 0, 0), looking at it.
Camera ObliqueCamera(double x = 0) {
  return synth::LookAtCamera(320, 240, 60, Vector3d(x, 0, 0), 150, 45, 0);
}

// The town of the tests: four buildings and the ground (a huge flat slab, id "ground").
std::vector<CityBuilding> Town(double dh_b = 0, bool with_c = true, double dh_d = 0,
                               bool with_new = false) {
  std::vector<CityBuilding> b = {Box("a", -40, -10, -20, 10, 12),
                                 Box("b", -10, -10, 10, 10, 15 + dh_b),
                                 Box("d", 20, -10, 40, 10, 18 + dh_d)};
  if (with_c) b.push_back(Box("c", -75, 15, -55, 30, 10));
  if (with_new) b.push_back(Box("e", -12, -35, 8, -20, 9));
  return b;
}

CityModel Model(std::vector<CityBuilding> b) {
  CityTransform t;
  t.origin = Vector3d(500000, 5400000, 50);
  for (CityBuilding& x : b)
    for (Vector3d& v : x.vertices) v += t.origin;
  return MakeCityModel(std::move(b), t, "test");
}

// What the depth engine would measure of `world`: its z-depth (ground at z = 0 included).
ImageF32 MeasuredDepth(std::vector<CityBuilding> world, const Camera& cam) {
  world.push_back(Box("ground", -500, -500, 500, 500, 0, -1));
  const CityModel m = Model(std::move(world));
  return RenderModel(m, cam).depth;
}

const BuildingEvidence& Find(const KeyFrameChange& c, const std::string& id) {
  for (const BuildingEvidence& e : c.buildings)
    if (e.id == id) return e;
  throw std::runtime_error("no evidence for " + id);
}

TEST(ModelViewTest, DepthIsTheRayPlaneDepthOfTheRoof) {
  const CityModel m = Model({Box("slab", -200, -200, 200, 200, 10)});
  const Camera cam = ObliqueCamera();
  const ModelView v = RenderModel(m, cam);
  int roof = 0;
  for (int y = 0; y < cam.height(); y += 7) {
    for (int x = 0; x < cam.width(); x += 5) {
      if (!(v.depth(x, y) > 0)) continue;
      ASSERT_EQ(v.BuildingAt(x, y), 0);
      if (v.up(x, y) < 0.99) continue;
      ++roof;
      // The plane z = 10 of the sequence frame (origin removed, identity similarity), in the
      // camera's frame: n_c = R^T e_z, d_c = n . C - 10.
      const Vector3d n = cam.R().transpose() * Vector3d(0, 0, 1);
      const double z = RayPlaneDepth(cam, Vector2d(x + 0.5, y + 0.5), n, cam.C().z() - 10);
      EXPECT_NEAR(v.depth(x, y), z, 1e-4 * z);
    }
  }
  EXPECT_GT(roof, 100);
  ASSERT_EQ(v.visible.size(), 1u);
  EXPECT_EQ(v.num_culled_in, 1);
}

TEST(ModelViewTest, BuildingsOutsideTheFrustumAreCulled) {
  std::vector<CityBuilding> b = Town();
  b.push_back(Box("far", 2000, 2000, 2010, 2010, 10));
  const CityModel m = Model(b);
  const ModelView v = RenderModel(m, ObliqueCamera());
  EXPECT_EQ(v.num_culled_in, 4);
  EXPECT_EQ(v.visible.size(), 4u);
}

TEST(ChangeAnalysisTest, EachLabelFromAnEditedTown) {
  const Camera cam = ObliqueCamera();
  const CityModel model = Model(Town());
  // The world: b raised 3 m, c demolished, d lowered 4 m, e new.
  const ImageF32 depth = MeasuredDepth(Town(3.0, false, -4.0, true), cam);
  const ModelView view = RenderModel(model, cam);
  KeyFrameMeasurement m;
  m.image = "k.png";
  m.camera = cam;
  m.depth = depth.view();
  m.inverse_depth_step = 1e-5;
  // The detector's box around the new building (its projected bounds), no outline.
  const CityModel e_only = Model({Box("e", -12, -35, 8, -20, 9)});
  const ModelView ev = RenderModel(e_only, cam);
  ASSERT_EQ(ev.visible.size(), 1u);
  m.rois.push_back(Roi(ev.visible[0].x0, ev.visible[0].y0, ev.visible[0].x1, ev.visible[0].y1));
  ChangeOptions o;
  const KeyFrameChange c = AnalyseKeyFrame(model, view, m, o);
  EXPECT_EQ(Find(c, "a").label, ChangeLabel::kUnchanged);
  EXPECT_NEAR(Find(c, "a").dh, 0.0, 0.05);
  EXPECT_EQ(Find(c, "b").label, ChangeLabel::kHeightChanged);
  EXPECT_NEAR(Find(c, "b").dh, 3.0, 0.1);
  EXPECT_EQ(Find(c, "c").label, ChangeLabel::kDemolished);
  EXPECT_GT(Find(c, "c").gone_share, 0.9);
  EXPECT_EQ(Find(c, "d").label, ChangeLabel::kHeightChanged);
  EXPECT_NEAR(Find(c, "d").dh, -4.0, 0.1);
  ASSERT_EQ(c.new_buildings.size(), 1u);
  EXPECT_NEAR(c.new_buildings[0].height, 9.0, 0.3);
  // Its roof (20 x 15 m) and the facade cells the camera sees.
  EXPECT_GT(c.new_buildings[0].area_m2(), 0.8 * 300);
  EXPECT_LT(c.new_buildings[0].area_m2(), 1.3 * 300);
  for (const BuildingEvidence& e : c.buildings) EXPECT_GT(e.probability, 0.5) << e.id;
  // The JSON names every building with its label.
  const nlohmann::json j = KeyFrameChangeToJson(model, c);
  EXPECT_EQ(j["buildings"].size(), 4u);
  EXPECT_EQ(j["new"].size(), 1u);
  // The overlay is the image's size.
  ImageU8 image(cam.width(), cam.height(), 3);
  EXPECT_EQ(DrawChangeOverlay(image.view(), view, c, m).width(), cam.width());
}

TEST(ChangeAnalysisTest, NoiseBelowTheLevelOfDetectionIsUnchanged) {
  const Camera cam = ObliqueCamera();
  const CityModel model = Model(Town());
  ImageF32 depth = MeasuredDepth(Town(), cam);
  // One-step quantisation noise of a coarse sweep: uniform in +-0.5 % of depth.
  std::uint32_t h = 1;
  for (int y = 0; y < depth.height(); ++y)
    for (int x = 0; x < depth.width(); ++x) {
      h = h * 1664525u + 1013904223u;
      const float u = static_cast<float>(h >> 8) / 16777216.0f - 0.5f;
      if (depth(x, y) > 0) depth(x, y) *= 1.0f + 0.01f * u;
    }
  KeyFrameMeasurement m;
  m.camera = cam;
  m.depth = depth.view();
  m.inverse_depth_step = 0.005 / 150;
  const KeyFrameChange c = AnalyseKeyFrame(model, RenderModel(model, cam), m, {});
  for (const BuildingEvidence& e : c.buildings) {
    EXPECT_EQ(e.label, ChangeLabel::kUnchanged) << e.id << " dh " << e.dh << " lod " << e.lod;
    EXPECT_GT(e.sigma_step, 0.1);
  }
}

TEST(ChangeAnalysisTest, TooFewMeasuredPixelsIsUnobserved) {
  const Camera cam = ObliqueCamera();
  const CityModel model = Model(Town());
  ImageF32 depth(cam.width(), cam.height(), 1);  // nothing measured
  KeyFrameMeasurement m;
  m.camera = cam;
  m.depth = depth.view();
  const KeyFrameChange c = AnalyseKeyFrame(model, RenderModel(model, cam), m, {});
  for (const BuildingEvidence& e : c.buildings) EXPECT_EQ(e.label, ChangeLabel::kUnobserved);
  ImageF32 small(10, 10, 1);
  m.depth = small.view();
  EXPECT_THROW(AnalyseKeyFrame(model, RenderModel(model, cam), m, {}), InputError);
}

TEST(ChangeFusionTest, OneBadKeyFrameDoesNotFlipTheLabel) {
  const CityModel model = Model(Town());
  ChangeOptions o;
  auto frame = [&](const std::string& name, double dh, long long roof) {
    KeyFrameChange c;
    c.image = name;
    BuildingEvidence e;
    e.building = 1;
    e.id = "b";
    e.measured_pixels = roof + 100;
    e.roof_pixels = roof;
    e.dh = dh;
    e.dh_spread = 0.5;
    e.sigma_step = 0.3;
    e.sigma_dh = 1.2533 * 0.5 / std::sqrt(roof / o.correlation_pixels);
    e.lod = std::max(o.min_lod_m, 1.96 * e.sigma_dh);
    LabelEvidence(o, &e);
    c.buildings.push_back(e);
    return c;
  };
  ChangeFusion fusion(model, o);
  fusion.Add(frame("1.png", 2.0, 2000));
  fusion.Add(frame("2.png", 2.1, 2500));
  const KeyFrameChange bad = frame("3.png", 0.1, 400);
  EXPECT_EQ(bad.buildings[0].label, ChangeLabel::kUnchanged);
  fusion.Add(bad);
  const ChangeSummary s = fusion.Result();
  ASSERT_EQ(s.buildings.size(), 4u);
  const FusedBuilding& b = s.buildings[1];
  EXPECT_EQ(b.label, ChangeLabel::kHeightChanged);
  EXPECT_GT(b.dh, 1.8);
  EXPECT_LT(b.dh, 2.1);
  EXPECT_EQ(b.key_frames.size(), 3u);
  // Buildings no key-frame measured are unobserved.
  EXPECT_EQ(s.buildings[0].label, ChangeLabel::kUnobserved);
  EXPECT_EQ(s.Count(ChangeLabel::kUnobserved), 3);
}

TEST(ChangeFusionTest, NewBuildingsSeenTwiceAreOne) {
  const CityModel model = Model(Town());
  ChangeFusion fusion(model, {});
  auto frame = [](const std::string& name, int x0) {
    KeyFrameChange c;
    c.image = name;
    NewBuildingEvidence n;
    for (int x = x0; x < x0 + 10; ++x)
      for (int y = 0; y < 8; ++y) n.cells.emplace_back(x, y);
    n.height = 9;
    n.pixels = 500;
    n.probability = 0.9;
    c.new_buildings.push_back(n);
    return c;
  };
  fusion.Add(frame("1.png", 0));
  fusion.Add(frame("2.png", 2));    // overlaps the first
  fusion.Add(frame("3.png", 100));  // elsewhere
  const ChangeSummary s = fusion.Result();
  ASSERT_EQ(s.new_buildings.size(), 2u);
  EXPECT_EQ(s.new_buildings[0].key_frames.size(), 2u);
  EXPECT_EQ(s.new_buildings[0].area_m2, 12 * 8);
  // Footprint: the hull of the cells, in model file coordinates.
  ASSERT_EQ(s.new_buildings[0].footprint.size(), 4u);
  EXPECT_NEAR(s.new_buildings[0].footprint[0].x(), 500000.0, 1e-9);
  EXPECT_NEAR(s.new_buildings[0].ground_z, 50.0, 1e-9);
  const nlohmann::json j = ChangeSummaryToJson(model, s, {});
  EXPECT_EQ(j["counts"]["new"], 2);
  // A fusion restored from the saved state (a resumed run) continues as the one that saved it.
  ChangeFusion restored(model, {});
  restored.LoadState(fusion.SaveState(), "state");
  EXPECT_EQ(restored.SaveState(), fusion.SaveState());
  restored.Add(frame("4.png", 200));
  fusion.Add(frame("4.png", 200));
  EXPECT_EQ(ChangeSummaryToJson(model, restored.Result(), {}),
            ChangeSummaryToJson(model, fusion.Result(), {}));
  const std::string state = fusion.SaveState();
  EXPECT_THROW(restored.LoadState(std::string_view(state).substr(0, state.size() - 3), "S"),
               InputError);
}

TEST(ModelGuidedRoisTest, BoxesCoverARaisedRoofAndSkipCoveredOnes) {
  const Camera cam = ObliqueCamera();
  const CityModel model = Model(Town());
  const ModelView view = RenderModel(model, cam);
  ChangeOptions o;
  const std::vector<Roi> rois = ModelGuidedRois(model, view, 640, 480, o);
  ASSERT_EQ(rois.size(), 4u);
  // b raised by 6 m stays inside its model box (stored pixels are twice the view's).
  const ModelView raised = RenderModel(Model({Box("b", -10, -10, 10, 10, 21)}), cam);
  ASSERT_EQ(raised.visible.size(), 1u);
  const ModelView::Visible& r = raised.visible[0];
  const Roi& b = rois[1];
  EXPECT_LE(b.x0, 2 * r.x0);
  EXPECT_LE(b.y0, 2 * r.y0);
  EXPECT_GE(b.x1, 2 * r.x1);
  EXPECT_GE(b.y1, 2 * r.y1);
  EXPECT_EQ(b.label, "city model");
  const std::vector<Roi> detected = {Roi(b.x0 - 2, b.y0 - 2, b.x1 + 2, b.y1 + 2)};
  EXPECT_EQ(AddModelGuidedRois(detected, rois).size(), 4u);  // b's box is covered
}

TEST(ChangeOptionsTest, JsonRoundTripAndValidation) {
  ChangeOptions o;
  o.min_lod_m = 0.9;
  const ChangeOptions back = nlohmann::json(o).get<ChangeOptions>();
  EXPECT_EQ(back.min_lod_m, 0.9);
  EXPECT_THROW(nlohmann::json({{"min_lod", 1}}).get<ChangeOptions>(), InputError);
  o.demolished_share = 0;
  EXPECT_EQ(o.Validate().field, "demolished_share");
  EXPECT_EQ(o.Validate().message(), "demolished_share = 0 must be in (0, 1]");
}

}  // namespace
}  // namespace skysweep::change
