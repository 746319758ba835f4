// City models: the transform, the OBJ and CityGML readers and their errors, and the synthetic
// town's model files read back.
#include "skysweep/change/city_model.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>

#include "skysweep/core/error.h"
#include "skysweep/synth/town.h"
#include "skysweep/synth/town_changes.h"

namespace skysweep::change {
namespace {

namespace fs = std::filesystem;

class CityModelTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("city_model_test_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Write(const std::string& name, const std::string& text) {
    const std::string path = (dir_ / name).string();
    std::ofstream(path) << text;
    return path;
  }
  // The message of the InputError that f throws ("" when none).
  template <typename F>
  static std::string ErrorOf(F&& f) {
    try {
      f();
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
  fs::path dir_;
};

// Two boxes as OBJ groups, at UTM-like coordinates.
const char* kTwoBoxesObj = R"(# two buildings
v 500000 5400000 100
v 500010 5400000 100
v 500010 5400010 100
v 500000 5400010 100
v 500000 5400000 112
v 500010 5400000 112
v 500010 5400010 112
v 500000 5400010 112
o house_a
f 5 6 7 8
f 1 2 6 5
o house_b
f 1 2 3
)";

TEST_F(CityModelTest, TransformMapsAtUtmScaleWithoutLosingPrecision) {
  CityTransform t;
  t.origin = Vector3d(512345.678, 5403210.987, 250.0);
  t.scale = 0.5;
  t.rotation = Eigen::AngleAxisd(0.3, Vector3d(0.2, 0.1, 1).normalized()).toRotationMatrix();
  t.translation = Vector3d(1, -2, 3);
  EXPECT_TRUE(t.Validate().empty());
  const Vector3d x(512346.001, 5403211.002, 251.003);
  const Vector3d seq = t.ToSequence(x);
  EXPECT_LT((t.FromSequence(seq) - x).norm(), 1e-9);
  // 1 mm in the file is 0.5 mm in the sequence frame, exactly enough to see.
  EXPECT_NEAR((t.ToSequence(x + Vector3d(0.001, 0, 0)) - seq).norm(), 0.0005, 1e-9);
}

TEST_F(CityModelTest, TransformThatIsNotASimilarityIsRefused) {
  CityTransform t;
  t.rotation(0, 1) = 0.1;
  EXPECT_EQ(t.Validate().field, "rotation");
  EXPECT_NE(t.Validate().detail.find("is not a rotation"), std::string::npos);
  t.rotation = Matrix3d::Identity();
  t.rotation(2, 2) = -1;  // a reflection
  EXPECT_EQ(t.Validate().field, "rotation");
  EXPECT_NE(t.Validate().detail.find("is not a rotation"), std::string::npos);
  t.rotation = Matrix3d::Identity();
  t.scale = 0;
  EXPECT_EQ(t.Validate().field, "scale");
  EXPECT_EQ(t.Validate().detail, "= 0 must be finite and > 0");
}

TEST_F(CityModelTest, TransformFileReadsQuaternionOrMatrixAndNamesBadFields) {
  const std::string q = Write("q.json",
                              R"({"origin": [500000, 5400000, 0], "scale": 2,
                                  "quaternion": [0.70710678118654752, 0, 0, 0.70710678118654752],
                                  "translation": [1, 2, 3]})");
  const CityTransform t = ReadCityTransform(q);
  EXPECT_NEAR(t.rotation(1, 0), 1.0, 1e-12);  // 90 degrees about z
  EXPECT_NEAR(t.scale, 2.0, 0);
  const std::string out = (dir_ / "out.json").string();
  WriteCityTransform(out, t);
  const CityTransform back = ReadCityTransform(out);
  EXPECT_LT((back.rotation - t.rotation).norm(), 1e-15);
  EXPECT_EQ(back.origin, t.origin);

  EXPECT_NE(ErrorOf([&] {
              ReadCityTransform(Write("a.json", R"({"scael": 1})"));
            }).find("unknown field 'scael'"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] {
              ReadCityTransform(Write("b.json", R"({"rotation": [[1,0,0],[0,1,0],[0,0,2]]})"));
            }).find("rotation is not a rotation"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] {
              ReadCityTransform(Write("b.json", R"({"scale": -1})"));
            }).find("scale = -1 must be finite and > 0 (in " + (dir_ / "b.json").string() + ")"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] {
              ReadCityTransform(Write("c.json", R"({"origin": [1, "x", 3]})"));
            }).find("origin[1] is not a number"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { ReadCityTransform(Write("d.json", "{")); }).find("d.json: not JSON"),
            std::string::npos);
}

TEST_F(CityModelTest, ObjGroupsAreBuildingsPlacedByTheTransform) {
  CityTransform t;
  t.origin = Vector3d(500000, 5400000, 100);
  const CityModel m = ReadCityModel(Write("two.obj", kTwoBoxesObj), t);
  ASSERT_EQ(m.buildings.size(), 2u);
  EXPECT_EQ(m.buildings[0].id, "house_a");
  EXPECT_EQ(m.buildings[0].triangles.size(), 4u);  // two quads
  EXPECT_EQ(m.buildings[1].triangles.size(), 1u);
  EXPECT_NEAR(m.buildings[0].ground_z, 0.0, 1e-9);
  EXPECT_NEAR(m.buildings[0].top_z, 12.0, 1e-9);
  EXPECT_NEAR(m.buildings[0].bounds_max.x(), 10.0, 1e-9);
  EXPECT_EQ(m.Find("house_b"), 1);
  EXPECT_NEAR(m.HeightOf(Vector3d(3, 4, 7.5)), 7.5, 1e-12);
}

TEST_F(CityModelTest, BadObjFilesGetOneLineNamingFileAndElement) {
  const CityTransform t;
  auto error = [&](const std::string& text) {
    return ErrorOf([&] { ReadCityModelObj(Write("bad.obj", text), t); });
  };
  EXPECT_NE(error("v 0 0 nan\nv 1 0 0\nv 0 1 0\no a\nf 1 2 3\n")
                .find("bad.obj:1: vertex coordinate 2 is not a finite number ('nan')"),
            std::string::npos);
  EXPECT_NE(error("v 0 0 1e999\n").find("bad.obj:1: vertex coordinate 2"), std::string::npos);
  EXPECT_NE(error("v 0 0\n").find("bad.obj:1: vertex coordinate 2"), std::string::npos);
  EXPECT_NE(error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").find("outside any 'o' or 'g' group"),
            std::string::npos);
  EXPECT_NE(error("v 0 0 0\nv 1 0 0\nv 0 1 0\no a\nf 1 2 3\no empty\n")
                .find("bad.obj:6: building 'empty' is empty"),
            std::string::npos);
  EXPECT_NE(error("v 0 0 0\nv 1 0 0\nv 0 1 0\no a\nf 1 2 9\n").find("missing vertex"),
            std::string::npos);
  EXPECT_NE(error("# nothing\n").find("no building"), std::string::npos);
  EXPECT_NE(ErrorOf([&] { ReadCityModel((dir_ / "none.obj").string(), t); }).find("not found"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { ReadCityModel(Write("m.ply", "ply"), t); }).find("unknown city model"),
            std::string::npos);
}

const char* kCityGml = R"(<?xml version="1.0" encoding="UTF-8"?>
<core:CityModel xmlns:core="http://www.opengis.net/citygml/2.0"
    xmlns:bldg="http://www.opengis.net/citygml/building/2.0" xmlns:gml="http://www.opengis.net/gml">
 <core:cityObjectMember><bldg:Building gml:id="BLDG_1">
  <bldg:lod2MultiSurface><gml:MultiSurface>
   <gml:surfaceMember><gml:Polygon><gml:exterior><gml:LinearRing><gml:posList srsDimension="3">
     0 0 20 10 0 20 10 10 20 0 10 20 0 0 20</gml:posList></gml:LinearRing></gml:exterior></gml:Polygon>
   </gml:surfaceMember>
   <gml:surfaceMember><gml:Polygon><gml:exterior><gml:LinearRing><gml:posList srsDimension="3">
     0 0 10 10 0 10 10 0 20 0 0 20 0 0 10</gml:posList></gml:LinearRing></gml:exterior></gml:Polygon>
   </gml:surfaceMember>
  </gml:MultiSurface></bldg:lod2MultiSurface>
 </bldg:Building></core:cityObjectMember>
 <core:cityObjectMember><bldg:Building gml:id="BLDG_2">
  <bldg:lod1MultiSurface><gml:MultiSurface><gml:surfaceMember><gml:Polygon><gml:exterior>
   <gml:LinearRing><gml:posList srsDimension="3">20 0 10 30 0 10 30 10 10 20 0 10</gml:posList>
   </gml:LinearRing></gml:exterior></gml:Polygon></gml:surfaceMember></gml:MultiSurface>
  </bldg:lod1MultiSurface>
 </bldg:Building></core:cityObjectMember>
</core:CityModel>
)";

TEST_F(CityModelTest, CityGmlBuildingsAreKeyedByGmlIdAndTriangulated) {
  CityTransform t;
  t.origin = Vector3d(0, 0, 10);
  const CityModel m = ReadCityModel(Write("city.gml", kCityGml), t);
  ASSERT_EQ(m.buildings.size(), 2u);
  EXPECT_EQ(m.buildings[0].id, "BLDG_1");
  EXPECT_EQ(m.buildings[0].triangles.size(), 4u);  // two quads
  EXPECT_EQ(m.buildings[1].triangles.size(), 1u);
  EXPECT_NEAR(m.buildings[0].top_z, 10.0, 1e-9);
  EXPECT_NEAR(m.buildings[0].ground_z, 0.0, 1e-9);
}

TEST_F(CityModelTest, BadCityGmlFilesAreRefusedWithOneLine) {
  const CityTransform t;
  std::string dup = kCityGml;
  dup.replace(dup.find("BLDG_2"), 6, "BLDG_1");
  EXPECT_NE(ErrorOf([&] {
              ReadCityModelCityGml(Write("dup.gml", dup), t);
            }).find("dup.gml: gml:id 'BLDG_1' appears twice"),
            std::string::npos);
  std::string nan = kCityGml;
  nan.replace(nan.find("30 10 10"), 8, "30 nan 10");
  const std::string nan_error = ErrorOf([&] { ReadCityModelCityGml(Write("nan.gml", nan), t); });
  EXPECT_NE(nan_error.find("nan.gml: "), std::string::npos) << nan_error;
  EXPECT_EQ(nan_error.find('\n'), std::string::npos);
  EXPECT_NE(ErrorOf([&] { ReadCityModelCityGml(Write("x.gml", "<a><b></a>"), t); }).find("x.gml: "),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] {
              ReadCityModelCityGml(Write("e.gml", R"(<?xml version="1.0"?>
<core:CityModel xmlns:core="http://www.opengis.net/citygml/2.0"></core:CityModel>)"),
                                   t);
            }).find("no bldg:Building"),
            std::string::npos);
}

TEST_F(CityModelTest, SyntheticTownModelReadsTheSameFromObjAndCityGml) {
  synth::TownOptions to;
  to.size_m = 150;
  to.ground_extent_m = 400;
  const synth::Town town = synth::GenerateTown(to, 3);
  ASSERT_GT(town.buildings.size(), 3u);
  synth::TownChangeOptions co;
  const std::string obj = (dir_ / "city.obj").string(), gml = (dir_ / "city.gml").string();
  synth::WriteCityModelObj(town, co, obj);
  synth::WriteCityModelCityGml(town, co, gml);
  synth::WriteTownTransform(co, 1, (dir_ / "transform.json").string());
  const CityTransform t = ReadCityTransform((dir_ / "transform.json").string());
  const CityModel a = ReadCityModel(obj, t), b = ReadCityModel(gml, t);
  ASSERT_EQ(a.buildings.size(), town.buildings.size());
  ASSERT_EQ(b.buildings.size(), town.buildings.size());
  for (std::size_t i = 0; i < town.buildings.size(); ++i) {
    EXPECT_EQ(a.buildings[i].id, "b" + std::to_string(town.buildings[i].id));
    EXPECT_EQ(b.buildings[i].id, a.buildings[i].id);
    // Back in the town's frame within the files' 0.1 mm.
    Vector3d hi = Vector3d::Constant(-1e300);
    for (const synth::SceneTriangle& t : town.triangles)
      if (t.instance == town.buildings[i].id)
        for (const auto& v : t.v) hi = hi.cwiseMax(v.cast<double>());
    EXPECT_LT((a.buildings[i].bounds_max - hi).norm(), 2e-3);
    EXPECT_LT((b.buildings[i].bounds_min - a.buildings[i].bounds_min).norm(), 2e-3);
    EXPECT_LT((b.buildings[i].bounds_max - a.buildings[i].bounds_max).norm(), 2e-3);
    EXPECT_NEAR(a.buildings[i].height(), hi.z(), 2e-3);
  }
}

}  // namespace
}  // namespace skysweep::change
