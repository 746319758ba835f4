// Tests of the synth module: ground-truth depth consistency across a flight, exact COCO boxes,
// determinism across thread counts, analytic depth, options validation and the output folder.
#include "skysweep/synth/synth.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <sstream>

#include "skysweep/core/error.h"
#include "skysweep/io/depth_io.h"
#include "skysweep/io/image_io.h"
#include "skysweep/io/roi_mask.h"
#include "skysweep/io/sparse_model.h"

namespace skysweep::synth {
namespace {

namespace fs = std::filesystem;

FlightOptions SmallFlight(int frames = 3) {
  FlightOptions o;
  o.frames = frames;
  o.width = 640;
  o.height = 360;
  o.render.shadow_map_size = 2048;
  return o;
}

// Bilinear colour of `img` at continuous pixel coordinates (pixel centres at +0.5).
bool Sample(const ImageU8& img, double u, double v, double rgb[3]) {
  const double x = u - 0.5, y = v - 0.5;
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= img.width() || y0 + 1 >= img.height()) return false;
  const double fx = x - x0, fy = y - y0;
  for (int c = 0; c < 3; ++c) {
    rgb[c] = (1 - fx) * (1 - fy) * img(x0, y0, c) + fx * (1 - fy) * img(x0 + 1, y0, c) +
             (1 - fx) * fy * img(x0, y0 + 1, c) + fx * fy * img(x0 + 1, y0 + 1, c);
  }
  return true;
}

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Median |colour difference| between reference pixels and their re-projection into `other`,
// over pixels visible in both (the other view's own depth agrees within 1 %). Depths are scaled
// by `depth_factor`; the pixel set is always chosen with the true depths.
double ReprojectionMedian(const RenderedFrame& ref, const RenderedFrame& other, double depth_factor,
                          std::size_t* count) {
  std::vector<double> diffs;
  for (int y = 0; y < ref.depth.height(); ++y) {
    for (int x = 0; x < ref.depth.width(); ++x) {
      const double d = ref.depth(x, y);
      if (d <= 0) continue;
      const Vector2d p(x + 0.5, y + 0.5);
      const Vector3d X = ref.camera.BackProject(p, d);
      const auto q = other.camera.Project(X);
      if (!q || !other.camera.InImage(*q)) continue;
      const int qx = static_cast<int>(q->x()), qy = static_cast<int>(q->y());
      const double z_other = other.camera.WorldToCamera(X).z();
      const double d_other = other.depth(qx, qy);
      if (d_other <= 0 || std::abs(d_other - z_other) > 0.01 * z_other) continue;  // occluded
      const Vector3d Xp = ref.camera.BackProject(p, d * depth_factor);
      const auto qp = other.camera.Project(Xp);
      double rgb[3];
      if (!qp || !Sample(other.image, qp->x(), qp->y(), rgb)) continue;
      double diff = 0;
      for (int c = 0; c < 3; ++c) diff += std::abs(rgb[c] - ref.image(x, y, c));
      diffs.push_back(diff / 3);
    }
  }
  *count = diffs.size();
  return Median(diffs);
}

TEST(SynthGroundTruthTest, ReprojectedColoursAgreeAndFivePercentDepthErrorDoesNot) {
  // A five-image bundle: reference = middle frame, outer frames 2 baselines (7 m, ~6 % of the
  // 113 m viewing distance) away; a 5 % depth error moves the re-projection by ~1.7 px there.
  const std::vector<RenderedFrame> frames = RenderFlight(SmallFlight(5), 11);
  ASSERT_EQ(frames.size(), 5u);
  for (int k : {0, 4}) {
    std::size_t n_true = 0, n_bad = 0;
    const double m_true = ReprojectionMedian(frames[2], frames[k], 1.0, &n_true);
    const double m_bad = ReprojectionMedian(frames[2], frames[k], 1.05, &n_bad);
    std::printf(
        "ref 2 -> %d: median |dI| with GT depth %.2f (n=%zu), with depth x1.05 %.2f (n=%zu)\n", k,
        m_true, n_true, m_bad, n_bad);
    EXPECT_GT(n_true, 640u * 360u / 2);  // most pixels are visible in the neighbour
    // Measured (seed 11): 1.46 / 1.48 with GT depth, 7.37 / 7.28 with depth x 1.05.
    EXPECT_LT(m_true, 2.5);  // grey levels (of 255)
    EXPECT_GT(m_bad, 4.0 * m_true);
    EXPECT_GT(m_bad, 5.0);
  }
}

TEST(SynthGroundTruthTest, NadirDepthOverOpenFieldsEqualsAltitude) {
  TownOptions to;
  to.size_m = 200;
  const Town town = GenerateTown(to, 3);
  RenderOptions ro;
  ro.shadow_map_size = 512;
  ro.supersampling = 1;
  // Far outside the town only flat land is seen: z-depth = altitude for every pixel, and
  // oblique: the exact ray-plane depth.
  const Camera nadir = LookAtCamera(160, 120, 60, Vector3d(2000, 2000, 0), 137.5, 0, 0);
  const RenderedFrame f = RenderFrame(town, nadir, ro);
  double max_err = 0;
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 160; ++x) max_err = std::max(max_err, std::abs(f.depth(x, y) - 137.5));
  EXPECT_LT(max_err, 1e-4);
  const Camera oblique = LookAtCamera(160, 120, 60, Vector3d(-2000, 1500, 0), 200, 50, 200);
  const RenderedFrame g = RenderFrame(town, oblique, ro);
  const Vector3d n(0, 0, 1);
  double max_rel = 0;
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 160; ++x) {
      const Vector3d r = oblique.RayDirection(Vector2d(x + 0.5, y + 0.5));
      const double t = -oblique.C().z() / r.z();  // distance along the unit ray
      const double z = t * oblique.WorldToCamera(oblique.C() + r).z();
      max_rel = std::max(max_rel, std::abs(g.depth(x, y) - z) / z);
    }
  EXPECT_LT(max_rel, 1e-6);
  EXPECT_TRUE(f.boxes.empty());
}

TEST(SynthBoxesTest, EveryBoxEnclosesExactlyTheVisibleMaskPixels) {
  ViewsOptions vo;  // reuse the view protocol at a small size
  const Town town = GenerateTown(vo.town, 5);
  RenderOptions ro;
  ro.shadow_map_size = 1024;
  ro.supersampling = 1;
  const auto renderer = Renderer::Create(town, ro);
  int ignored = 0, kept = 0, hidden = 0;
  for (double off : {0.0, 60.0}) {
    for (double dist : {100.0, 300.0}) {
      const Camera cam = LookAtCamera(480, 270, 60, Vector3d(10, -20, 0), dist, off, 40);
      const RenderedFrame f = renderer->Render(cam);
      std::map<int, std::array<int, 4>> ext;  // id -> x0 y0 x1 y1
      std::map<int, long long> count;
      for (int y = 0; y < 270; ++y)
        for (int x = 0; x < 480; ++x) {
          const int id = f.instance_mask(x, y);
          if (id == 0) continue;
          auto it = ext.find(id);
          if (it == ext.end()) it = ext.emplace(id, std::array<int, 4>{x, y, x + 1, y + 1}).first;
          auto& e = it->second;
          e = {std::min(e[0], x), std::min(e[1], y), std::max(e[2], x + 1), std::max(e[3], y + 1)};
          ++count[id];
        }
      ASSERT_EQ(f.boxes.size(), ext.size()) << "one box per building with visible pixels";
      for (const BuildingBox& b : f.boxes) {
        ASSERT_TRUE(ext.count(b.instance)) << "box for a building with no visible pixel";
        const auto& e = ext[b.instance];
        EXPECT_EQ(b.x0, e[0]);
        EXPECT_EQ(b.y0, e[1]);
        EXPECT_EQ(b.x1, e[2]);
        EXPECT_EQ(b.y1, e[3]);
        EXPECT_EQ(b.visible_pixels, count[b.instance]);
        EXPECT_GE(b.full_pixels, b.visible_pixels);
        EXPECT_GT(b.visible_fraction, 0);
        EXPECT_LE(b.visible_fraction, 1);
        (b.ignore ? ignored : kept)++;
      }
      // Buildings whose footprint centre projects into the image but which have no visible pixel
      // (hidden behind others) must have no box.
      for (const Building& bd : town.buildings) {
        const Vector3d c = 0.5 * (bd.bounds_min + bd.bounds_max);
        const auto p = cam.Project(c);
        if (p && cam.InImage(*p) && !ext.count(bd.id)) ++hidden;
      }
    }
  }
  std::printf("boxes: %d kept, %d flagged ignore, %d hidden buildings without box\n", kept, ignored,
              hidden);
  EXPECT_GT(kept, 20);
  EXPECT_GT(ignored, 0);  // border-truncated / tiny / hidden ones are flagged, not dropped
}

TEST(SynthDeterminismTest, SameSeedSameBytesOnAnyThreadCountDifferentSeedDiffers) {
  FlightOptions one = SmallFlight(2), two = SmallFlight(2);
  one.render.num_threads = 1;
  two.render.num_threads = 2;
  one.render.sensor.noise_sigma = two.render.sensor.noise_sigma = 2.0;
  one.render.sensor.blur_sigma_px = two.render.sensor.blur_sigma_px = 0.7;
  const auto a = RenderFlight(one, 21), b = RenderFlight(two, 21), c = RenderFlight(one, 22);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_TRUE(
        std::equal(a[k].image.data(), a[k].image.data() + 640 * 360 * 3, b[k].image.data()));
    EXPECT_TRUE(std::equal(a[k].depth.data(), a[k].depth.data() + 640 * 360, b[k].depth.data()));
    EXPECT_TRUE(std::equal(a[k].instance_mask.data(), a[k].instance_mask.data() + 640 * 360,
                           b[k].instance_mask.data()));
    ASSERT_EQ(a[k].boxes.size(), b[k].boxes.size());
  }
  EXPECT_FALSE(std::equal(a[0].image.data(), a[0].image.data() + 640 * 360 * 3, c[0].image.data()));
  const Town t1 = GenerateTown({}, 21), t2 = GenerateTown({}, 22);
  EXPECT_NE(t1.triangles.size(), t2.triangles.size());
}

std::string ReadBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(SynthFolderTest, CompleteReadableAndByteIdenticalAcrossThreadCounts) {
  const fs::path root = fs::path(SKYSWEEP_BINARY_DIR) / "synth_test_out";
  fs::remove_all(root);
  FlightOptions o = SmallFlight(2);
  o.width = 320;
  o.height = 180;
  o.render.num_threads = 1;
  RunSynthFlight(o, 9, (root / "a").string());
  o.render.num_threads = 2;
  RunSynthFlight(o, 9, (root / "b").string());
  std::vector<std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(root / "a"))
    if (e.is_regular_file()) files.push_back(fs::relative(e.path(), root / "a").string());
  std::sort(files.begin(), files.end());
  const std::vector<std::string> expected = {
      "annotations.json",   "depth/000000.pfm",  "depth/000001.pfm",   "images/000000.png",
      "images/000001.png",  "masks/000000.png",  "masks/000001.png",   "scene.json",
      "sparse/cameras.txt", "sparse/images.txt", "sparse/points3D.txt"};
  EXPECT_EQ(files, expected);
  for (const std::string& f : files)
    EXPECT_EQ(ReadBytes(root / "a" / f), ReadBytes(root / "b" / f)) << f;
  // Nothing temporary left behind.
  for (const auto& e : fs::directory_iterator(root))
    EXPECT_TRUE(e.path().filename() == "a" || e.path().filename() == "b") << e.path();

  // Readers: COLMAP model, PFM depth, 16-bit masks, COCO.
  const Town town = GenerateTown(o.town, 9);
  const std::vector<Camera> cams = FlightCameras(town, o);
  const SparseModel model = ReadSparseModel((root / "a" / "sparse").string());
  ASSERT_EQ(model.images.size(), 2u);
  const ColmapImage* im = model.FindImage("000001.png");
  ASSERT_NE(im, nullptr);
  const Camera cam = model.CameraOf(im->id);
  EXPECT_LT((cam.C() - cams[1].C()).norm(), 1e-9);
  EXPECT_LT((cam.R() - cams[1].R()).norm(), 1e-9);
  EXPECT_LT((cam.K() - cams[1].K()).norm(), 1e-9);
  const auto frames = RenderFlight(o, 9);
  const ImageF32 depth = ReadPfm((root / "a" / "depth" / "000001.pfm").string());
  EXPECT_TRUE(std::equal(depth.data(), depth.data() + 320 * 180, frames[1].depth.data()));
  const cv::Mat mask =
      cv::imread((root / "a" / "masks" / "000001.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(mask.type(), CV_16UC1);
  EXPECT_TRUE(std::equal(mask.ptr<std::uint16_t>(0), mask.ptr<std::uint16_t>(0) + 320 * 180,
                         frames[1].instance_mask.data()));
  const nlohmann::json coco = nlohmann::json::parse(ReadBytes(root / "a" / "annotations.json"));
  EXPECT_EQ(coco["images"].size(), 2u);
  EXPECT_EQ(coco["annotations"].size(), frames[0].boxes.size() + frames[1].boxes.size());
  // Each annotation's segmentation polygons rasterise (pixel centres inside) to its instance's
  // mask pixels, but for the half-pixel simplification along slanted edges.
  long long mask_pixels = 0, agree = 0, extra = 0;
  for (const auto& ann : coco["annotations"]) {
    if (ann["image_id"] != 2) continue;
    std::vector<Polygon> outline;
    for (const auto& flat : ann["segmentation"]) {
      Polygon p;
      for (std::size_t i = 0; i + 1 < flat.size(); i += 2)
        p.push_back({flat[i].get<double>(), flat[i + 1].get<double>()});
      outline.push_back(p);
    }
    ImageU8 filled(320, 180, 1);
    filled.Fill(0);
    FillOutline(outline, MaskGrid{}, 1, &filled);
    const int id = ann["instance_id"];
    for (int y = 0; y < 180; ++y) {
      for (int x = 0; x < 320; ++x) {
        const bool in_mask = frames[1].instance_mask(x, y) == id;
        mask_pixels += in_mask;
        agree += in_mask && filled(x, y);
        extra += !in_mask && filled(x, y);
      }
    }
  }
  ASSERT_GT(mask_pixels, 0);
  EXPECT_GT(static_cast<double>(agree) / mask_pixels, 0.97);
  EXPECT_LT(static_cast<double>(extra) / mask_pixels, 0.03);
  const nlohmann::json scene = nlohmann::json::parse(ReadBytes(root / "a" / "scene.json"));
  EXPECT_EQ(scene["seeds"][0], 9);
  EXPECT_EQ(scene["options"]["width"], 320);
  EXPECT_EQ(scene["options"].get<FlightOptions>().frames, 2);
  fs::remove_all(root);
}

// RunSynth with a scene.json repeats its run: the file's options replace the request's (here a
// different size and town), only the thread count stays the request's.
TEST(SynthRequestTest, OptionsFileRepeatsTheRun) {
  const fs::path root = fs::path(SKYSWEEP_BINARY_DIR) / "synth_request_test";
  fs::remove_all(root);
  SynthRequest first;
  first.mode = SynthMode::kFlight;
  first.flight = SmallFlight(2);
  first.flight.width = 160;
  first.flight.height = 96;
  first.seed = 5;
  first.out_dir = (root / "a").string();
  RunSynth(first);
  SynthRequest again;
  again.mode = SynthMode::kFlight;
  again.flight = SmallFlight(3);
  again.flight.town.density = 0.2;
  again.flight.render.num_threads = 2;
  again.seed = 5;
  again.options_file = (root / "a" / "scene.json").string();
  again.out_dir = (root / "b").string();
  RunSynth(again);
  for (const char* f : {"images/000000.png", "images/000001.png", "sparse/images.txt"})
    EXPECT_EQ(ReadBytes(root / "a" / f), ReadBytes(root / "b" / f)) << f;
  EXPECT_FALSE(fs::exists(root / "b" / "images" / "000002.png"));
  again.options_file = (root / "missing.json").string();
  again.out_dir = (root / "c").string();
  EXPECT_THROW(RunSynth(again), InputError);
  EXPECT_FALSE(fs::exists(root / "c"));
  fs::remove_all(root);
}

TEST(SynthFolderTest, WriterWithoutFinishLeavesNothing) {
  const fs::path out = fs::path(SKYSWEEP_BINARY_DIR) / "synth_test_unfinished";
  fs::remove_all(out);
  {
    SynthFolderWriter w(out.string());
    const auto frames = RenderFlight(SmallFlight(1), 1);
    w.Add(frames[0]);
  }
  for (const auto& e : fs::directory_iterator(SKYSWEEP_BINARY_DIR))
    EXPECT_EQ(e.path().filename().string().find("synth_test_unfinished"), std::string::npos)
        << e.path();
}

TEST(SynthDatasetTest, DisjointSplitsWithCompleteFolders) {
  const fs::path root = fs::path(SKYSWEEP_BINARY_DIR) / "synth_test_dataset";
  fs::remove_all(root);
  DatasetOptions o;
  o.train = 3;
  o.val = 2;
  o.images_per_scene = 2;
  o.width = 256;
  o.height = 144;
  o.render.shadow_map_size = 512;
  o.town.size_m = 250;
  RunSynthDataset(o, 4, root.string());
  const auto train = nlohmann::json::parse(ReadBytes(root / "train" / "scene.json"));
  const auto val = nlohmann::json::parse(ReadBytes(root / "val" / "scene.json"));
  EXPECT_EQ(train["frames"], 3);
  EXPECT_EQ(val["frames"], 2);
  std::set<std::uint64_t> ts, vs;
  for (const auto& s : train["seeds"]) ts.insert(s.get<std::uint64_t>());
  for (const auto& s : val["seeds"]) vs.insert(s.get<std::uint64_t>());
  EXPECT_EQ(ts.size(), 2u);
  for (std::uint64_t s : vs) EXPECT_EQ(ts.count(s), 0u);
  EXPECT_EQ(ReadSparseModel((root / "val" / "sparse").string()).images.size(), 2u);
  EXPECT_TRUE(fs::exists(root / "train" / "images" / "000002.png"));
  fs::remove_all(root);
}

TEST(SynthOptionsTest, ValidationNamesTheField) {
  FlightOptions o;
  o.off_nadir_deg = 95;
  EXPECT_EQ(o.Validate().message(), "off_nadir_deg = 95 must be in [0, 80]");
  o = FlightOptions();
  o.render.supersampling = 9;
  EXPECT_EQ(o.Validate().field, "render.supersampling");
  o = FlightOptions();
  o.render.sensor.exposure = 0;
  EXPECT_EQ(o.Validate().field, "render.sensor.exposure");
  o = FlightOptions();
  o.town.max_storeys = 30;
  EXPECT_EQ(o.Validate().field, "town.max_storeys");
  try {
    RenderFlight(o, 1);
    ADD_FAILURE() << "max_storeys 30 accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "town.max_storeys");
  }
  EXPECT_TRUE(FlightOptions().Validate().empty());
  EXPECT_TRUE(ViewsOptions().Validate().empty());
  EXPECT_TRUE(DatasetOptions().Validate().empty());
  // JSON round trip.
  FlightOptions f;
  f.altitude_m = 123;
  f.render.sensor.noise_sigma = 3;
  f.town.density = 0.4;
  const FlightOptions g = nlohmann::json(f).get<FlightOptions>();
  EXPECT_EQ(nlohmann::json(g).dump(), nlohmann::json(f).dump());
  // Integers are range-checked before conversion (a float beyond int range was undefined).
  const auto error_of = [](const char* text) {
    try {
      (void)nlohmann::json::parse(text).get<FlightOptions>();
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no InputError");
  };
  EXPECT_EQ(error_of(R"({"frames": 1e300})"),
            "frames: 1e+300 is not an integer in -2147483648..2147483647");
  EXPECT_EQ(error_of(R"({"town": {"max_storeys": -1e10}})"),
            "max_storeys: -1e+10 is not an integer in -2147483648..2147483647");
  // A misspelt key is an error at every level, not a silently kept default.
  EXPECT_EQ(error_of(R"({"altitude": 50})"), "unknown flight option 'altitude'");
  EXPECT_EQ(error_of(R"({"town": {"densty": 0.5}})"), "unknown town option 'densty'");
  EXPECT_EQ(error_of(R"({"render": {"sensor": {"noise": 2}}})"), "unknown sensor option 'noise'");
  EXPECT_EQ(error_of(R"({"rules": {"min_pixels": 2}})"), "unknown annotation rule 'min_pixels'");
}

TEST(SynthTownTest, VariedBuildingsAndContent) {
  const Town town = GenerateTown({}, 7);
  std::set<int> kinds, roofs, shapes;
  int max_storeys = 0;
  for (const Building& b : town.buildings) {
    kinds.insert(static_cast<int>(b.kind));
    roofs.insert(static_cast<int>(b.roof));
    shapes.insert(static_cast<int>(b.footprint.size()));
    max_storeys = std::max(max_storeys, b.storeys);
  }
  std::set<int> materials;
  for (const SceneTriangle& t : town.triangles) materials.insert(static_cast<int>(t.material));
  std::printf("town: %zu buildings, %zu triangles, %zu materials, max %d storeys\n",
              town.buildings.size(), town.triangles.size(), materials.size(), max_storeys);
  EXPECT_EQ(kinds.size(), 3u);
  EXPECT_EQ(roofs.size(), 3u);
  EXPECT_GE(shapes.size(), 3u);  // rectangles, L (2), U (3) or courtyard (4)
  EXPECT_GE(max_storeys, 6);
  EXPECT_LT(town.triangles.size(), 200000u);
  for (Material m : {Material::kCar, Material::kTreeCrown, Material::kHedge, Material::kRoofTiles})
    EXPECT_TRUE(materials.count(static_cast<int>(m))) << ToString(m);
}

}  // namespace
}  // namespace skysweep::synth

namespace skysweep::synth {
namespace {

TEST(SynthCamerasTest, StripLooksAtTheTownCentreAndOrbitAtItsBuilding) {
  const Town town = GenerateTown({}, 2);
  FlightOptions o;
  o.frames = 5;
  const std::vector<Camera> strip = FlightCameras(town, o);
  ASSERT_EQ(strip.size(), 5u);
  // Middle frame: the optical axis meets the ground at the origin; constant baseline, altitude.
  const Camera& mid = strip[2];
  const Vector3d axis = mid.OpticalAxis();
  const Vector3d hit = mid.C() + (-mid.C().z() / axis.z()) * axis;
  EXPECT_LT(hit.head<2>().norm(), 1e-6);
  EXPECT_NEAR(std::acos(-axis.z()) * 180 / M_PI, o.off_nadir_deg, 1e-9);
  for (int k = 1; k < 5; ++k) {
    EXPECT_NEAR((strip[k].C() - strip[k - 1].C()).norm(), o.speed_m_per_frame, 1e-9);
    EXPECT_NEAR(strip[k].C().z(), o.altitude_m, 1e-9);
  }
  // Image x axis stays horizontal (no roll).
  EXPECT_NEAR(mid.R().col(0).z(), 0, 1e-12);

  o.orbit = true;
  o.altitude_m = 15;
  o.orbit_radius_m = 40;
  o.speed_m_per_frame = 2;
  const std::vector<Camera> orbit = FlightCameras(town, o);
  for (const Camera& c : orbit) {
    EXPECT_NEAR(c.C().z(), 15, 1e-9);
    const auto p = c.Project(c.C() + 50 * c.OpticalAxis());
    ASSERT_TRUE(p.has_value());
    EXPECT_NEAR(p->x(), c.width() / 2.0, 1e-6);
  }
  EXPECT_NEAR((orbit[1].C() - orbit[0].C()).norm(), 2.0, 0.01);
}

TEST(SynthCamerasTest, LookAtCameraConvention) {
  // Nadir, azimuth 0: image x = east, image y = south, principal point at the image centre.
  const Camera c = LookAtCamera(200, 100, 90, Vector3d(10, 20, 0), 50, 0, 0);
  EXPECT_LT((c.C() - Vector3d(10, 20, 50)).norm(), 1e-12);
  EXPECT_LT((c.R().col(0) - Vector3d(1, 0, 0)).norm(), 1e-12);
  EXPECT_LT((c.R().col(1) - Vector3d(0, -1, 0)).norm(), 1e-12);
  EXPECT_NEAR(c.fx(), 100.0, 1e-12);  // hfov 90: f = W / 2
  const auto p = c.Project(Vector3d(10, 20, 0));
  ASSERT_TRUE(p.has_value());
  EXPECT_NEAR(p->x(), 100, 1e-9);
  EXPECT_NEAR(p->y(), 50, 1e-9);
}

}  // namespace
}  // namespace skysweep::synth

namespace skysweep::synth {
namespace {

TEST(SynthSensorTest, EffectsChangeOnlyTheImage) {
  const Town town = GenerateTown({}, 8);
  RenderOptions ro;
  ro.shadow_map_size = 1024;
  const auto renderer = Renderer::Create(town, ro);
  const Camera cam = LookAtCamera(320, 180, 60, Vector3d(0, 0, 0), 150, 30, 10);
  const RenderedFrame clean = renderer->Render(cam);
  SensorOptions s;
  s.noise_sigma = 4;
  s.blur_sigma_px = 1;
  s.exposure = 1.3;
  s.white_balance_r = 1.1;
  const RenderedFrame noisy = renderer->Render(cam, {}, s);
  const int n = 320 * 180;
  EXPECT_TRUE(std::equal(clean.depth.data(), clean.depth.data() + n, noisy.depth.data()));
  EXPECT_TRUE(std::equal(clean.instance_mask.data(), clean.instance_mask.data() + n,
                         noisy.instance_mask.data()));
  double diff = 0, mean_clean = 0, mean_noisy = 0;
  for (int k = 0; k < 3 * n; ++k) {
    diff += std::abs(clean.image.data()[k] - noisy.image.data()[k]);
    mean_clean += clean.image.data()[k];
    mean_noisy += noisy.image.data()[k];
  }
  EXPECT_GT(diff / (3 * n), 3.0);
  EXPECT_GT(mean_noisy, mean_clean * 1.05);  // exposure 1.3 brightens
  s.exposure = 0;
  EXPECT_THROW(renderer->Render(cam, {}, s), InputError);
}

}  // namespace
}  // namespace skysweep::synth
