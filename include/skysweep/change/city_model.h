// A city model (buildings as triangle meshes) registered to a sequence's COLMAP frame, for change
// detection (change.h).
//
// Frames: the model file's coordinates (often UTM east / north / height, ~10^6 m) are first moved
// to a local origin in double precision, X_local = X_file - origin; the similarity of
// transform.json then maps them into the sequence (COLMAP) frame, X_seq = scale * R * X_local + t.
// The model's up axis is its z axis: heights (above a building's ground, its lowest vertex) are
// measured along R * e_z in the sequence frame and in model units (metres).
//
// Readers: OBJ (one `o` or `g` group per building, the group name is the building id) through
// tinyobjloader, CityGML (bldg:Building keyed by gml:id, its BuildingParts and boundary surfaces
// merged, polygons triangulated) through libcitygml. A file's srsName is not interpreted: the
// transform alone places the model. Errors are one line naming the file and the element.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "skysweep/core/error.h"

namespace skysweep::change {

using Eigen::Matrix3d;
using Eigen::Vector3d;

// X_seq = scale * rotation * (X_file - origin) + translation.
struct CityTransform {
  Vector3d origin = Vector3d::Zero();  // local origin in the model file's coordinates
  double scale = 1.0;                  // > 0
  Matrix3d rotation = Matrix3d::Identity();
  Vector3d translation = Vector3d::Zero();

  Vector3d ToSequence(const Vector3d& x_file) const;
  Vector3d FromSequence(const Vector3d& x_seq) const;        // inverse (model file coordinates)
  Vector3d UpInSequence() const { return rotation.col(2); }  // the model's z axis, unit
  // Empty when valid (finite, scale > 0, rotation orthonormal with det +1 within 1e-6), else the
  // field at fault.
  FieldError Validate() const;
};

// Reads transform.json (at most kMaxCityTransformBytes): {"origin": [x, y, z], "scale": s,
// "rotation": [[3x3 row-major]] or "quaternion": [w, x, y, z], "translation": [x, y, z]} (origin,
// rotation and translation optional). Refuses a transform that is not a similarity, naming the file
// and field.
CityTransform ReadCityTransform(const std::string& path);
// A transform.json holds a few hundred bytes; a larger file than this is refused unread.
inline constexpr std::uint64_t kMaxCityTransformBytes = 1 << 20;
void WriteCityTransform(const std::string& path, const CityTransform& transform);

struct CityBuilding {
  std::string id;                          // OBJ group name / gml:id
  std::vector<Vector3d> vertices;          // sequence frame
  std::vector<Eigen::Vector3i> triangles;  // indices into vertices
  // Model frame (local, z up, model units): lowest and highest vertex height, footprint bounds.
  double ground_z = 0, top_z = 0;
  double min_x = 0, min_y = 0, max_x = 0, max_y = 0;
  Vector3d bounds_min = Vector3d::Zero(), bounds_max = Vector3d::Zero();  // sequence frame

  double height() const { return top_z - ground_z; }
};

struct CityModel {
  std::string source;  // the file it was read from
  CityTransform transform;
  std::vector<CityBuilding> buildings;

  // Index of the building with this id, or -1.
  int Find(const std::string& id) const;
  // Height of a sequence-frame point in the model frame (along the model's z, model units).
  double HeightOf(const Vector3d& x_seq) const;
  // Model-frame (x, y) of a sequence-frame point.
  Eigen::Vector2d PlanOf(const Vector3d& x_seq) const;
  // The model's ground height at model-frame (x, y): the median ground of the buildings within
  // `radius` (model units) of it, else of all buildings.
  double GroundNear(const Eigen::Vector2d& xy, double radius = 150.0) const;
};

// The budgets of the city model readers. A file beyond one is refused before its parser
// allocates anything from it, with one line naming the limit and the environment variable that
// raises it. Counts are those of the file's text: OBJ `v` / `f` lines and named groups, CityGML
// start tags named Building (any prefix, BuildingParts not counted) and element nesting; the
// CityGML vertex and triangle counts are checked after libcitygml's parse (the file size bounds
// that parse: about 5 bytes of memory per byte of file).
struct CityModelLimits {
  // Largest file, bytes, > 0. SKYSWEEP_CITY_MODEL_MAX_MB (MiB).
  std::uint64_t max_file_bytes = std::uint64_t{256} << 20;
  // Most buildings, > 0. SKYSWEEP_CITY_MODEL_MAX_BUILDINGS.
  std::int64_t max_buildings = 1'000'000;
  // Most vertices (OBJ `v` lines; CityGML polygon vertices), > 0. SKYSWEEP_CITY_MODEL_MAX_VERTICES.
  std::int64_t max_vertices = 20'000'000;
  // Most faces (OBJ `f` lines; CityGML triangles after tessellation), > 0.
  // SKYSWEEP_CITY_MODEL_MAX_FACES.
  std::int64_t max_faces = 40'000'000;
  // Deepest CityGML element nesting, > 0 (CityGML buildings nest well under 100 levels).
  // SKYSWEEP_CITY_MODEL_MAX_XML_DEPTH.
  std::int64_t max_xml_depth = 256;

  // The defaults above, each replaced by its environment variable when that is set. InputError
  // naming the variable when one is not a positive integer.
  static CityModelLimits FromEnvironment();
};

// Reads an OBJ or CityGML city model (chosen by the extension: .obj, .gml / .xml / .citygml) and
// places it with `transform`. Throws InputError naming the file and the element for: no
// building, a building without triangles, non-finite vertices, faces referring to missing
// vertices, duplicate building ids, a file beyond `limits`. A CityGML file must be UTF-8 (or
// ASCII, ISO-8859-x, windows-125x) and hold no DTD (`<!DOCTYPE`, `<!ENTITY`): the reader refuses
// one, naming its line, before the XML parser sees the file, so no entity is ever expanded or
// resolved and no file other than `path` is opened.
CityModel ReadCityModel(const std::string& path, const CityTransform& transform,
                        const CityModelLimits& limits = CityModelLimits::FromEnvironment());
CityModel ReadCityModelObj(const std::string& path, const CityTransform& transform,
                           const CityModelLimits& limits = CityModelLimits::FromEnvironment());
CityModel ReadCityModelCityGml(const std::string& path, const CityTransform& transform,
                               const CityModelLimits& limits = CityModelLimits::FromEnvironment());

// Builds a model from meshes already in model file coordinates (tests, synthetic towns).
CityModel MakeCityModel(std::vector<CityBuilding> buildings_in_file_frame,
                        const CityTransform& transform, const std::string& source = "");

}  // namespace skysweep::change
