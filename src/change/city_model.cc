// City model: the registration transform, its JSON file, model assembly and the OBJ reader.
#include "skysweep/change/city_model.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#define TINYOBJLOADER_USE_DOUBLE 1
#include <tiny_obj_loader.h>

#include "city_model_input.h"
#include "skysweep/core/error.h"
#include "skysweep/io/image_io.h"

namespace skysweep::change {

namespace fs = std::filesystem;
using nlohmann::json;

// ---------------------------------------------------------------------------------------------
// Transform

Vector3d CityTransform::ToSequence(const Vector3d& x_file) const {
  return scale * (rotation * (x_file - origin)) + translation;
}

Vector3d CityTransform::FromSequence(const Vector3d& x_seq) const {
  return rotation.transpose() * (x_seq - translation) / scale + origin;
}

FieldError CityTransform::Validate() const {
  if (!origin.allFinite()) return {"origin", "must be finite"};
  if (!(std::isfinite(scale) && scale > 0)) {
    return InvalidField("scale") << "= " << scale << " must be finite and > 0";
  }
  if (!rotation.allFinite()) return {"rotation", "must be finite"};
  if (!translation.allFinite()) return {"translation", "must be finite"};
  if ((rotation.transpose() * rotation - Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6 ||
      rotation.determinant() < 0) {
    return {"rotation",
            "is not a rotation (orthonormal, det +1 within 1e-6): the transform must "
            "be a similarity"};
  }
  return {};
}

namespace {

Vector3d JsonVector3(const json& j, const std::string& path, const char* field) {
  SKYSWEEP_REQUIRE(j.is_array() && j.size() == 3)
      << path << ": " << field << " must be an array of 3 numbers";
  Vector3d v;
  for (int i = 0; i < 3; ++i) {
    SKYSWEEP_REQUIRE(j[i].is_number()) << path << ": " << field << "[" << i << "] is not a number";
    v[i] = j[i].get<double>();
  }
  return v;
}

}  // namespace

CityTransform ReadCityTransform(const std::string& path) {
  std::error_code ec;
  const std::uintmax_t size = fs::is_regular_file(path, ec) ? fs::file_size(path, ec) : 0;
  SKYSWEEP_REQUIRE(size <= kMaxCityTransformBytes)
      << path << ": " << size << " bytes, more than the " << (kMaxCityTransformBytes >> 10)
      << " KiB a city transform may have (it holds a few hundred)";
  const std::string text = ReadFileToString(path, "city transform");
  SKYSWEEP_REQUIRE(text.size() <= kMaxCityTransformBytes)
      << path << ": more than the " << (kMaxCityTransformBytes >> 10)
      << " KiB a city transform may have (it holds a few hundred)";
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {  // parse_error, or out_of_range for a number like 1e999
    SKYSWEEP_FAIL() << path << ": not JSON (" << e.what() << ")";
  }
  SKYSWEEP_REQUIRE(j.is_object()) << path << ": must be a JSON object";
  for (const auto& item : j.items()) {
    static const char* kKnown[] = {"origin",     "scale",       "rotation",
                                   "quaternion", "translation", "srs"};
    SKYSWEEP_REQUIRE(std::find_if(std::begin(kKnown), std::end(kKnown),
                                  [&](const char* k) { return item.key() == k; }) !=
                     std::end(kKnown))
        << path << ": unknown field '" << item.key() << "'";
  }
  CityTransform t;
  if (j.contains("origin")) t.origin = JsonVector3(j["origin"], path, "origin");
  if (j.contains("translation")) t.translation = JsonVector3(j["translation"], path, "translation");
  if (j.contains("scale")) {
    SKYSWEEP_REQUIRE(j["scale"].is_number()) << path << ": scale is not a number";
    t.scale = j["scale"].get<double>();
  }
  SKYSWEEP_REQUIRE(!(j.contains("rotation") && j.contains("quaternion")))
      << path << ": give rotation or quaternion, not both";
  if (j.contains("rotation")) {
    const json& r = j["rotation"];
    SKYSWEEP_REQUIRE(r.is_array() && r.size() == 3)
        << path << ": rotation must be 3 rows of 3 numbers";
    for (int i = 0; i < 3; ++i) {
      const Vector3d row = JsonVector3(r[i], path, ("rotation[" + std::to_string(i) + "]").c_str());
      t.rotation.row(i) = row.transpose();
    }
  } else if (j.contains("quaternion")) {
    const json& q = j["quaternion"];
    SKYSWEEP_REQUIRE(q.is_array() && q.size() == 4 &&
                     std::all_of(q.begin(), q.end(), [](const json& v) { return v.is_number(); }))
        << path << ": quaternion must be [w, x, y, z]";
    Eigen::Quaterniond quat(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(),
                            q[3].get<double>());
    SKYSWEEP_REQUIRE(std::abs(quat.norm() - 1.0) < 1e-6)
        << path << ": quaternion must have unit norm, got " << quat.norm();
    t.rotation = quat.toRotationMatrix();
  }
  ThrowIfInvalid(t.Validate(), path);
  return t;
}

void WriteCityTransform(const std::string& path, const CityTransform& t) {
  json j;
  j["origin"] = {t.origin.x(), t.origin.y(), t.origin.z()};
  j["scale"] = t.scale;
  json rows = json::array();
  for (int i = 0; i < 3; ++i)
    rows.push_back({t.rotation(i, 0), t.rotation(i, 1), t.rotation(i, 2)});
  j["rotation"] = rows;
  j["translation"] = {t.translation.x(), t.translation.y(), t.translation.z()};
  WriteFileAtomically(path, [&](const std::string& temp) {
    std::ofstream f(temp);
    f << std::setprecision(17) << j.dump(2) << "\n";
    f.close();
    SKYSWEEP_REQUIRE(f.good()) << temp << ": write error";
  });
}

// ---------------------------------------------------------------------------------------------
// Limits

namespace {

// A positive integer from environment variable `name`, or `fallback` when it is unset or empty.
std::int64_t PositiveFromEnvironment(const char* name, std::int64_t fallback) {
  const char* text = std::getenv(name);
  if (text == nullptr || *text == '\0') return fallback;
  std::int64_t value = 0;
  const char* end = text + std::char_traits<char>::length(text);
  const auto [ptr, error] = std::from_chars(text, end, value);
  SKYSWEEP_REQUIRE(error == std::errc() && ptr == end && value > 0)
      << "environment variable " << name << "='" << text << "' is not a positive integer";
  return value;
}

}  // namespace

CityModelLimits CityModelLimits::FromEnvironment() {
  CityModelLimits l;
  constexpr std::int64_t kMaxMiB = std::int64_t{1} << 40;  // keeps the bytes within 64 bits
  const std::int64_t mib = PositiveFromEnvironment(
      "SKYSWEEP_CITY_MODEL_MAX_MB", static_cast<std::int64_t>(l.max_file_bytes >> 20));
  l.max_file_bytes = static_cast<std::uint64_t>(std::min(mib, kMaxMiB)) << 20;
  l.max_buildings = PositiveFromEnvironment("SKYSWEEP_CITY_MODEL_MAX_BUILDINGS", l.max_buildings);
  l.max_vertices = PositiveFromEnvironment("SKYSWEEP_CITY_MODEL_MAX_VERTICES", l.max_vertices);
  l.max_faces = PositiveFromEnvironment("SKYSWEEP_CITY_MODEL_MAX_FACES", l.max_faces);
  l.max_xml_depth = PositiveFromEnvironment("SKYSWEEP_CITY_MODEL_MAX_XML_DEPTH", l.max_xml_depth);
  return l;
}

namespace internal {

void CheckCityModelLimit(const std::string& where, long long count, long long limit,
                         const char* what, const char* variable) {
  SKYSWEEP_REQUIRE(count <= limit)
      << where << ": " << count << " " << what << ", more than the limit of " << limit << " (set "
      << variable << " to raise it)";
}

std::string ReadCityModelFile(const std::string& path, const CityModelLimits& limits) {
  std::error_code ec;
  SKYSWEEP_REQUIRE(fs::is_regular_file(path, ec)) << path << ": city model not found";
  const auto too_large = [&](std::uintmax_t bytes) {
    SKYSWEEP_FAIL() << path << ": " << bytes << " bytes, more than the limit of "
                    << limits.max_file_bytes << " bytes (" << (limits.max_file_bytes >> 20)
                    << " MiB; set SKYSWEEP_CITY_MODEL_MAX_MB to raise it)";
  };
  const std::uintmax_t size = fs::file_size(path, ec);
  if (!ec && size > limits.max_file_bytes) too_large(size);
  std::string text = ReadFileToString(path, "city model");
  if (text.size() > limits.max_file_bytes) too_large(text.size());  // it grew while read
  return text;
}

}  // namespace internal

// ---------------------------------------------------------------------------------------------
// Model

int CityModel::Find(const std::string& id) const {
  for (std::size_t i = 0; i < buildings.size(); ++i)
    if (buildings[i].id == id) return static_cast<int>(i);
  return -1;
}

double CityModel::HeightOf(const Vector3d& x_seq) const {
  return transform.rotation.col(2).dot(x_seq - transform.translation) / transform.scale;
}

Eigen::Vector2d CityModel::PlanOf(const Vector3d& x_seq) const {
  const Vector3d local =
      transform.rotation.transpose() * (x_seq - transform.translation) / transform.scale;
  return local.head<2>();
}

double CityModel::GroundNear(const Eigen::Vector2d& xy, double radius) const {
  std::vector<double> near, all;
  for (const CityBuilding& b : buildings) {
    const double cx = 0.5 * (b.min_x + b.max_x), cy = 0.5 * (b.min_y + b.max_y);
    all.push_back(b.ground_z);
    if (std::hypot(cx - xy.x(), cy - xy.y()) <= radius) near.push_back(b.ground_z);
  }
  std::vector<double>& v = near.empty() ? all : near;
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

CityModel MakeCityModel(std::vector<CityBuilding> buildings, const CityTransform& transform,
                        const std::string& source) {
  ThrowIfInvalid(transform.Validate().Prefixed("transform"));
  CityModel model;
  model.source = source;
  model.transform = transform;
  const std::string where = source.empty() ? "city model" : source;
  SKYSWEEP_REQUIRE(!buildings.empty()) << where << ": no building";
  std::map<std::string, int> seen;
  for (CityBuilding& b : buildings) {
    SKYSWEEP_REQUIRE(!b.id.empty()) << where << ": a building without an id";
    SKYSWEEP_REQUIRE(seen.emplace(b.id, 1).second)
        << where << ": building '" << b.id << "' appears twice";
    SKYSWEEP_REQUIRE(!b.triangles.empty()) << where << ": building '" << b.id << "' is empty";
    for (const Eigen::Vector3i& t : b.triangles)
      for (int k = 0; k < 3; ++k)
        SKYSWEEP_REQUIRE(t[k] >= 0 && t[k] < static_cast<int>(b.vertices.size()))
            << where << ": building '" << b.id << "' has a face with a missing vertex " << t[k];
    b.ground_z = b.min_x = b.min_y = 1e300;
    b.top_z = b.max_x = b.max_y = -1e300;
    b.bounds_min = Vector3d::Constant(1e300);
    b.bounds_max = Vector3d::Constant(-1e300);
    for (Vector3d& v : b.vertices) {
      SKYSWEEP_REQUIRE(v.allFinite())
          << where << ": building '" << b.id << "' has a non-finite vertex";
      const Vector3d local = v - transform.origin;  // model frame before the similarity
      b.ground_z = std::min(b.ground_z, local.z());
      b.top_z = std::max(b.top_z, local.z());
      b.min_x = std::min(b.min_x, local.x());
      b.max_x = std::max(b.max_x, local.x());
      b.min_y = std::min(b.min_y, local.y());
      b.max_y = std::max(b.max_y, local.y());
      v = transform.ToSequence(v);
      b.bounds_min = b.bounds_min.cwiseMin(v);
      b.bounds_max = b.bounds_max.cwiseMax(v);
    }
  }
  model.buildings = std::move(buildings);
  return model;
}

// ---------------------------------------------------------------------------------------------
// Readers

namespace {
std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}
}  // namespace

CityModel ReadCityModel(const std::string& path, const CityTransform& transform,
                        const CityModelLimits& limits) {
  const std::string ext = Lower(fs::path(path).extension().string());
  if (ext == ".obj") return ReadCityModelObj(path, transform, limits);
  if (ext == ".gml" || ext == ".xml" || ext == ".citygml") {
    return ReadCityModelCityGml(path, transform, limits);
  }
  SKYSWEEP_FAIL() << path << ": unknown city model format '" << ext
                  << "' (use .obj or .gml / .citygml)";
}

namespace {

// tinyobjloader reads numbers leniently ("nan" or "1e999" become values without a word), so the
// vertex lines are checked first: every `v` line must carry three finite numbers. The vertex,
// face and group lines are counted against `limits` on the way, before tinyobjloader allocates.
void CheckObjLines(const std::string& text, const std::string& path,
                   const CityModelLimits& limits) {
  std::istringstream lines(text);
  std::string line;
  int number = 0;
  long long vertices = 0, faces = 0, groups = 0;
  while (std::getline(lines, line)) {
    ++number;
    if (line.size() < 2 || (line[1] != ' ' && line[1] != '\t')) continue;
    if (line[0] == 'f') {
      internal::CheckCityModelLimit(path, ++faces, limits.max_faces, "faces",
                                    "SKYSWEEP_CITY_MODEL_MAX_FACES");
    }
    if (line[0] == 'o' || line[0] == 'g') {
      internal::CheckCityModelLimit(path, ++groups, limits.max_buildings, "groups (buildings)",
                                    "SKYSWEEP_CITY_MODEL_MAX_BUILDINGS");
    }
    if (line[0] != 'v') continue;
    internal::CheckCityModelLimit(path, ++vertices, limits.max_vertices, "vertices",
                                  "SKYSWEEP_CITY_MODEL_MAX_VERTICES");
    std::istringstream fields(line.substr(2));
    for (int k = 0; k < 3; ++k) {
      std::string token;
      fields >> token;
      char* end = nullptr;
      const double value = std::strtod(token.c_str(), &end);
      SKYSWEEP_REQUIRE(!token.empty() && end == token.c_str() + token.size() &&
                       std::isfinite(value))
          << path << ":" << number << ": vertex coordinate " << k << " is not a finite number"
          << (token.empty() ? "" : " ('" + token + "')");
    }
  }
}

// One building per named group of the parsed OBJ (a reopened group adds to its building), with
// its own vertex list; *index receives group name -> building.
std::vector<CityBuilding> ObjBuildings(const tinyobj::ObjReader& reader, const std::string& path,
                                       std::map<std::string, int>* index) {
  const tinyobj::attrib_t& attrib = reader.GetAttrib();
  const int num_vertices = static_cast<int>(attrib.vertices.size() / 3);
  std::vector<CityBuilding> buildings;
  for (const tinyobj::shape_t& shape : reader.GetShapes()) {
    if (shape.mesh.indices.empty()) continue;
    SKYSWEEP_REQUIRE(!shape.name.empty())
        << path << ": faces outside any 'o' or 'g' group (each building needs a named group)";
    auto [it, inserted] = index->emplace(shape.name, static_cast<int>(buildings.size()));
    if (inserted) {
      buildings.emplace_back();
      buildings.back().id = shape.name;
    }
    CityBuilding& b = buildings[it->second];
    std::map<int, int> local;  // OBJ vertex -> building vertex
    const auto& ids = shape.mesh.indices;
    for (std::size_t f = 0; f + 2 < ids.size(); f += 3) {
      Eigen::Vector3i tri;
      for (int k = 0; k < 3; ++k) {
        const int v = ids[f + k].vertex_index;
        SKYSWEEP_REQUIRE(v >= 0 && v < num_vertices)
            << path << ": building '" << shape.name << "' has a face with a missing vertex "
            << v + 1;
        auto [lit, fresh] = local.emplace(v, static_cast<int>(b.vertices.size()));
        if (fresh)
          b.vertices.emplace_back(attrib.vertices[3 * v], attrib.vertices[3 * v + 1],
                                  attrib.vertices[3 * v + 2]);
        tri[k] = lit->second;
      }
      b.triangles.push_back(tri);
    }
  }
  return buildings;
}

// Groups that only hold a name (no face) are buildings without geometry: an error naming the line.
void CheckNoEmptyGroups(const std::string& text, const std::string& path,
                        const std::map<std::string, int>& index) {
  std::istringstream lines(text);
  std::string line;
  int number = 0;
  while (std::getline(lines, line)) {
    ++number;
    if (line.size() > 2 && (line[0] == 'o' || line[0] == 'g') && line[1] == ' ') {
      std::string name = line.substr(2);
      while (!name.empty() && std::isspace(static_cast<unsigned char>(name.back())))
        name.pop_back();
      SKYSWEEP_REQUIRE(index.count(name) > 0)
          << path << ":" << number << ": building '" << name << "' is empty (no faces)";
    }
  }
}

}  // namespace

CityModel ReadCityModelObj(const std::string& path, const CityTransform& transform,
                           const CityModelLimits& limits) {
  const std::string text = internal::ReadCityModelFile(path, limits);
  CheckObjLines(text, path, limits);
  tinyobj::ObjReaderConfig config;
  config.triangulate = true;
  config.vertex_color = false;
  config.mtl_search_path = "";  // materials are not used
  tinyobj::ObjReader reader;
  const bool ok = reader.ParseFromString(text, "", config);
  SKYSWEEP_REQUIRE(ok) << path << ": "
                       << (reader.Error().empty() ? "not an OBJ file" : reader.Error());
  std::map<std::string, int> index;  // group name -> building
  std::vector<CityBuilding> buildings = ObjBuildings(reader, path, &index);
  CheckNoEmptyGroups(text, path, index);
  return MakeCityModel(std::move(buildings), transform, path);
}

}  // namespace skysweep::change
