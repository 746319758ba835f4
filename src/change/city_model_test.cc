// City models: the transform, the OBJ and CityGML readers and their errors, and the synthetic
// town's model files read back.
#include "skysweep/change/city_model.h"

#include <gtest/gtest.h>
#include <sys/inotify.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cstdlib>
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
  // A number beyond double range is nlohmann's out_of_range, not a parse error: the same line.
  EXPECT_NE(ErrorOf([&] {
              ReadCityTransform(Write("e.json", R"({"scale": 333333333e3333})"));
            }).find("e.json: not JSON ("),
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

// kCityGml with `prolog` between its XML declaration and its root element.
std::string CityGmlWithProlog(const std::string& prolog) {
  std::string text = kCityGml;
  text.insert(text.find('\n') + 1, prolog);
  return text;
}

// Counts the opens of one file (inotify IN_OPEN) from construction to Opens().
class OpenWatch {
 public:
  explicit OpenWatch(const std::string& path) : fd_(inotify_init1(IN_NONBLOCK | IN_CLOEXEC)) {
    EXPECT_GE(fd_, 0);
    EXPECT_GE(inotify_add_watch(fd_, path.c_str(), IN_OPEN), 0) << path;
  }
  ~OpenWatch() { ::close(fd_); }
  int Opens() {
    alignas(inotify_event) char buffer[4096];
    int opens = 0;
    for (ssize_t n; (n = ::read(fd_, buffer, sizeof(buffer))) > 0;) {
      for (ssize_t at = 0; at < n;) {
        const auto* e = reinterpret_cast<const inotify_event*>(buffer + at);
        opens += (e->mask & IN_OPEN) != 0;
        at += static_cast<ssize_t>(sizeof(inotify_event) + e->len);
      }
    }
    return opens;
  }

 private:
  int fd_;
};

TEST_F(CityModelTest, CityGmlWithAnExternalEntityIsRefusedAndTheEntityFileNeverOpened) {
  const CityTransform t;
  const std::string secret = Write("secret.txt", "password");
  OpenWatch watch(secret);
  std::string xxe = CityGmlWithProlog("<!DOCTYPE core:CityModel [\n  <!ENTITY x SYSTEM \"file://" +
                                      secret + "\">\n]>\n");
  xxe.insert(xxe.find("<bldg:lod2MultiSurface>"), "<gml:name>&x;</gml:name>");
  EXPECT_EQ(ErrorOf([&] { ReadCityModel(Write("xxe.gml", xxe), t); }),
            (dir_ / "xxe.gml").string() +
                ":2: a DTD declaration (<!DOCTYPE) is not allowed in a city model (its entities "
                "could read other files or expand without bound)");
  // The same behind a UTF-8 byte order mark, a comment and a processing instruction, as a lone
  // ENTITY, as a parameter entity, over several lines.
  const std::string prologs[] = {
      "<!-- a comment -->\n<?pi data?>\n<!DOCTYPE a SYSTEM \"file://" + secret + "\">\n",
      "<!ENTITY x SYSTEM \"file://" + secret + "\">\n",
      "<!DOCTYPE a [<!ENTITY % p SYSTEM \"file://" + secret + "\"> %p;]>\n",
      "<!DOCTYPE\n a\n SYSTEM\n \"" + secret + "\">\n"};
  for (const std::string& prolog : prologs) {
    const std::string message = ErrorOf(
        [&] { ReadCityModel(Write("p.gml", "\xEF\xBB\xBF" + CityGmlWithProlog(prolog)), t); });
    EXPECT_NE(message.find("p.gml:"), std::string::npos) << prolog;
    EXPECT_NE(message.find("a DTD declaration (<!"), std::string::npos) << message;
  }
  // Encodings the scan cannot read are refused rather than handed on: UTF-16 (with and without
  // a byte order mark) and a declared encoding that is not ASCII-compatible.
  std::string utf16 = "\xFF\xFE";
  for (char c : CityGmlWithProlog("<!DOCTYPE a SYSTEM \"" + secret + "\">\n")) {
    utf16 += c;
    utf16 += '\0';
  }
  EXPECT_NE(ErrorOf([&] {
              ReadCityModel(Write("u16.gml", utf16), t);
            }).find("u16.gml: not UTF-8 (UTF-16, UTF-32 or EBCDIC)"),
            std::string::npos);
  EXPECT_NE(
      ErrorOf([&] { ReadCityModel(Write("u16b.gml", utf16.substr(2)), t); }).find("not UTF-8"),
      std::string::npos);
  std::string declared = kCityGml;
  declared.replace(declared.find("UTF-8"), 5, "UTF-16");
  EXPECT_NE(ErrorOf([&] {
              ReadCityModel(Write("d.gml", declared), t);
            }).find("d.gml:1: encoding 'UTF-16' is not read"),
            std::string::npos);
  EXPECT_EQ(watch.Opens(), 0) << "a city model reader opened the entity's file";
  // The watch sees an open when there is one.
  { std::ifstream(secret).get(); }
  EXPECT_EQ(watch.Opens(), 1);
  // A DOCTYPE in a comment or a CDATA section is text, not a declaration: the file reads.
  std::string commented = CityGmlWithProlog("<!-- <!DOCTYPE a> -->\n");
  commented.insert(commented.find("<bldg:lod2MultiSurface>"),
                   "<gml:name><![CDATA[<!DOCTYPE a> <b>]]></gml:name>");
  EXPECT_EQ(ReadCityModel(Write("c.gml", commented), t).buildings.size(), 2u);
}

TEST_F(CityModelTest, EntityExpansionFileIsRefusedBeforeParsing) {
  // The classic "billion laughs": ten levels of ten references, 10^9 copies of "lol".
  std::string laughs = "<!DOCTYPE lolz [\n <!ENTITY lol \"lol\">\n";
  for (int i = 1; i <= 9; ++i) {
    laughs += " <!ENTITY lol" + std::to_string(i) + " \"";
    for (int k = 0; k < 10; ++k)
      laughs += "&lol" + (i == 1 ? std::string() : std::to_string(i - 1)) + ";";
    laughs += "\">\n";
  }
  laughs += "]>\n";
  std::string text = CityGmlWithProlog(laughs);
  text.insert(text.find("<bldg:lod2MultiSurface>"), "<gml:name>&lol9;</gml:name>");
  const std::string message = ErrorOf([&] { ReadCityModel(Write("lol.gml", text), {}); });
  EXPECT_NE(message.find("lol.gml:2: a DTD declaration (<!DOCTYPE) is not allowed"),
            std::string::npos)
      << message;
}

TEST_F(CityModelTest, FilesBeyondTheLimitsAreRefusedNamingTheLimit) {
  const CityTransform t;
  const std::string gml = Write("city.gml", kCityGml), obj = Write("city.obj", kTwoBoxesObj);
  CityModelLimits small;
  small.max_file_bytes = 100;
  for (const std::string& path : {gml, obj}) {
    const std::string message = ErrorOf([&] { ReadCityModel(path, t, small); });
    EXPECT_EQ(message, path + ": " + std::to_string(fs::file_size(path)) +
                           " bytes, more than the limit of 100 bytes (0 MiB; set "
                           "SKYSWEEP_CITY_MODEL_MAX_MB to raise it)");
  }
  small = CityModelLimits{};
  small.max_buildings = 1;
  EXPECT_EQ(ErrorOf([&] { ReadCityModel(gml, t, small); }),
            gml +
                ": 2 buildings, more than the limit of 1 (set "
                "SKYSWEEP_CITY_MODEL_MAX_BUILDINGS to raise it)");
  EXPECT_EQ(ErrorOf([&] { ReadCityModel(obj, t, small); }),
            obj +
                ": 2 groups (buildings), more than the limit of 1 (set "
                "SKYSWEEP_CITY_MODEL_MAX_BUILDINGS to raise it)");
  small = CityModelLimits{};
  small.max_vertices = 7;
  EXPECT_NE(ErrorOf([&] {
              ReadCityModel(obj, t, small);
            }).find(": 8 vertices, more than the limit of 7 (set SKYSWEEP_CITY_MODEL_MAX_VERTICES"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] {
              ReadCityModel(gml, t, small);
            }).find(": 10 vertices, more than the limit of 7"),
            std::string::npos);
  small = CityModelLimits{};
  small.max_faces = 2;
  EXPECT_NE(ErrorOf([&] {
              ReadCityModel(obj, t, small);
            }).find(": 3 faces, more than the limit of 2 (set SKYSWEEP_CITY_MODEL_MAX_FACES"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] {
              ReadCityModel(gml, t, small);
            }).find(": 4 triangles, more than the limit of 2"),
            std::string::npos);
  // Nesting: the line of the element that goes too deep. kCityGml nests 10 levels (posList).
  small = CityModelLimits{};
  small.max_xml_depth = 9;
  EXPECT_EQ(ErrorOf([&] { ReadCityModel(gml, t, small); }),
            gml +
                ":6: 10 levels of nested elements, more than the limit of 9 (set "
                "SKYSWEEP_CITY_MODEL_MAX_XML_DEPTH to raise it)");
  small.max_xml_depth = 10;
  EXPECT_EQ(ReadCityModel(gml, t, small).buildings.size(), 2u);
  // 10^6 nested elements (a 7 MB file) are refused by the default limit, not parsed.
  std::string deep = "<?xml version=\"1.0\"?>\n";
  for (int i = 0; i < 1000000; ++i) deep += "<a>";
  EXPECT_NE(ErrorOf([&] {
              ReadCityModel(Write("deep.gml", deep), t);
            }).find("deep.gml:2: 257 levels of nested elements, more than the limit of 256"),
            std::string::npos);
  // A transform file far beyond what a transform needs is refused unread.
  const std::string big = Write("transform.json", std::string(kMaxCityTransformBytes + 1, ' '));
  EXPECT_EQ(ErrorOf([&] { ReadCityTransform(big); }),
            big +
                ": 1048577 bytes, more than the 1024 KiB a city transform may have (it holds a "
                "few hundred)");
}

TEST_F(CityModelTest, LimitsComeFromTheEnvironment) {
  ::setenv("SKYSWEEP_CITY_MODEL_MAX_MB", "3", 1);
  ::setenv("SKYSWEEP_CITY_MODEL_MAX_BUILDINGS", "1", 1);
  ::setenv("SKYSWEEP_CITY_MODEL_MAX_XML_DEPTH", "12", 1);
  const CityModelLimits l = CityModelLimits::FromEnvironment();
  EXPECT_EQ(l.max_file_bytes, 3u << 20);
  EXPECT_EQ(l.max_buildings, 1);
  EXPECT_EQ(l.max_xml_depth, 12);
  EXPECT_EQ(l.max_vertices, CityModelLimits{}.max_vertices);
  // The readers' default is the environment's.
  EXPECT_NE(ErrorOf([&] {
              ReadCityModel(Write("city.gml", kCityGml), {});
            }).find("2 buildings, more than the limit of 1"),
            std::string::npos);
  ::setenv("SKYSWEEP_CITY_MODEL_MAX_BUILDINGS", "1e6", 1);
  EXPECT_EQ(ErrorOf([] { CityModelLimits::FromEnvironment(); }),
            "environment variable SKYSWEEP_CITY_MODEL_MAX_BUILDINGS='1e6' is not a positive "
            "integer");
  ::setenv("SKYSWEEP_CITY_MODEL_MAX_BUILDINGS", "-4", 1);
  EXPECT_NE(ErrorOf([] { CityModelLimits::FromEnvironment(); }), "");
  ::unsetenv("SKYSWEEP_CITY_MODEL_MAX_MB");
  ::unsetenv("SKYSWEEP_CITY_MODEL_MAX_BUILDINGS");
  ::unsetenv("SKYSWEEP_CITY_MODEL_MAX_XML_DEPTH");
  EXPECT_EQ(CityModelLimits::FromEnvironment().max_file_bytes, CityModelLimits{}.max_file_bytes);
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
