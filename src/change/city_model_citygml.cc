// CityGML reader (libcitygml): every top-level bldg:Building is one building, keyed by its gml:id;
// the polygons of its geometries, BuildingParts and boundary surfaces (any LoD) are merged and
// triangulated by libcitygml's tesselator.
#include <citygml/citygml.h>
#include <citygml/citygmllogger.h>
#include <citygml/citymodel.h>
#include <citygml/cityobject.h>
#include <citygml/geometry.h>
#include <citygml/polygon.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>

#include "skysweep/change/city_model.h"
#include "skysweep/core/error.h"

namespace skysweep::change {

namespace {

// Keeps the first error libcitygml reports (a parse error names the XML line).
class FirstErrorLogger final : public citygml::CityGMLLogger {
 public:
  FirstErrorLogger() : CityGMLLogger(LOGLEVEL::LL_ERROR) {}
  void log(LOGLEVEL level, const std::string& message, const char* /*file*/,
           int /*line*/) const override {
    if (level == LOGLEVEL::LL_ERROR && first_error_.empty()) first_error_ = message;
  }
  const std::string& first_error() const { return first_error_; }

 private:
  mutable std::string first_error_;
};

void AddPolygon(const citygml::Polygon& polygon, const std::string& path, CityBuilding* b) {
  const std::vector<TVec3d>& vertices = polygon.getVertices();
  const std::vector<unsigned int>& indices = polygon.getIndices();
  const int base = static_cast<int>(b->vertices.size());
  for (const TVec3d& v : vertices) {
    SKYSWEEP_REQUIRE(std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z))
        << path << ": building '" << b->id << "' polygon '" << polygon.getId()
        << "' has a non-finite coordinate";
    b->vertices.emplace_back(v.x, v.y, v.z);
  }
  for (std::size_t i = 0; i + 2 < indices.size(); i += 3) {
    SKYSWEEP_REQUIRE(indices[i] < vertices.size() && indices[i + 1] < vertices.size() &&
                     indices[i + 2] < vertices.size())
        << path << ": building '" << b->id << "' polygon '" << polygon.getId()
        << "' refers to a missing vertex";
    const Eigen::Vector3i t(base + static_cast<int>(indices[i]),
                            base + static_cast<int>(indices[i + 1]),
                            base + static_cast<int>(indices[i + 2]));
    // Rings repeat their first vertex at the end; the tesselator keeps it as a sliver.
    const Vector3d e1 = b->vertices[t[1]] - b->vertices[t[0]];
    const Vector3d e2 = b->vertices[t[2]] - b->vertices[t[0]];
    if (e1.cross(e2).norm() > 1e-12 * (e1.squaredNorm() + e2.squaredNorm()))
      b->triangles.push_back(t);
  }
}

void AddGeometry(const citygml::Geometry& g, const std::string& path, CityBuilding* b) {
  for (unsigned int i = 0; i < g.getPolygonsCount(); ++i) AddPolygon(*g.getPolygon(i), path, b);
  for (unsigned int i = 0; i < g.getGeometriesCount(); ++i) AddGeometry(g.getGeometry(i), path, b);
}

void AddCityObject(const citygml::CityObject& o, const std::string& path, CityBuilding* b) {
  for (unsigned int i = 0; i < o.getGeometriesCount(); ++i) AddGeometry(o.getGeometry(i), path, b);
  for (unsigned int i = 0; i < o.getChildCityObjectsCount(); ++i)
    AddCityObject(o.getChildCityObject(i), path, b);
}

}  // namespace

CityModel ReadCityModelCityGml(const std::string& path, const CityTransform& transform) {
  std::error_code ec;
  SKYSWEEP_REQUIRE(std::filesystem::is_regular_file(path, ec)) << path << ": city model not found";
  citygml::ParserParams params;
  params.tesselate = true;
  params.optimize = false;
  auto logger = std::make_shared<FirstErrorLogger>();
  std::shared_ptr<const citygml::CityModel> city;
  try {
    city = citygml::load(path, params, logger);
  } catch (const std::exception& e) {
    SKYSWEEP_FAIL() << path << ": not a CityGML file (" << e.what() << ")";
  } catch (...) {  // Xerces throws its own types
    SKYSWEEP_FAIL() << path << ": not a CityGML file (XML parse error"
                    << (logger->first_error().empty() ? "" : ": " + logger->first_error()) << ")";
  }
  SKYSWEEP_REQUIRE(city != nullptr)
      << path << ": not a CityGML file"
      << (logger->first_error().empty() ? "" : " (" + logger->first_error() + ")");
  std::vector<CityBuilding> buildings;
  std::map<std::string, int> seen;
  for (const auto& root : city->getRootCityObjects()) {
    if (root->getType() != citygml::CityObject::CityObjectsType::COT_Building) continue;
    CityBuilding b;
    b.id = root->getId();
    SKYSWEEP_REQUIRE(!b.id.empty()) << path << ": a bldg:Building without gml:id";
    SKYSWEEP_REQUIRE(seen.emplace(b.id, 1).second)
        << path << ": gml:id '" << b.id << "' appears twice";
    AddCityObject(*root, path, &b);
    SKYSWEEP_REQUIRE(!b.triangles.empty()) << path << ": building '" << b.id << "' has no polygons";
    buildings.push_back(std::move(b));
  }
  SKYSWEEP_REQUIRE(!buildings.empty()) << path << ": no bldg:Building";
  return MakeCityModel(std::move(buildings), transform, path);
}

}  // namespace skysweep::change
