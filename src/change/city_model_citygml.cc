// CityGML reader (libcitygml): every top-level bldg:Building is one building, keyed by its gml:id;
// the polygons of its geometries, BuildingParts and boundary surfaces (any LoD) are merged and
// triangulated by libcitygml's tesselator.
//
// libcitygml hands the file to Xerces-C with Xerces' defaults (DTDs read, entities expanded and
// resolved, external DTDs loaded) and offers no setting to change them, so the file is read into
// memory and scanned first (ScanCityGml): a DTD or any other markup declaration is refused, which
// leaves no entity to expand or resolve; the encoding must be one whose markup the scan reads
// byte by byte; nesting and buildings are counted against the limits. Only then does libcitygml
// parse the bytes, from memory (no file name reaches Xerces). Namespaces are off in libcitygml's
// reader, so Xerces loads no schema either.
#include <citygml/citygml.h>
#include <citygml/citygmllogger.h>
#include <citygml/citymodel.h>
#include <citygml/cityobject.h>
#include <citygml/geometry.h>
#include <citygml/polygon.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <istream>
#include <map>
#include <memory>
#include <streambuf>
#include <string_view>

#include "city_model_input.h"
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

// A read-only stream over bytes in memory (libcitygml parses from a std::istream).
class MemoryStreamBuf final : public std::streambuf {
 public:
  explicit MemoryStreamBuf(std::string& bytes) {
    setg(bytes.data(), bytes.data(), bytes.data() + bytes.size());
  }

 protected:
  pos_type seekoff(off_type off, std::ios_base::seekdir dir, std::ios_base::openmode) override {
    if (off != 0 || dir != std::ios_base::cur) return pos_type(off_type(-1));
    return pos_type(gptr() - eback());  // tellg()
  }
};

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// The encodings whose markup is plain ASCII bytes, as the scan reads it (and Xerces decodes).
bool AsciiCompatibleEncoding(const std::string& name) {
  const std::string e = Lower(name);
  static const char* kNames[] = {"utf-8", "utf8", "us-ascii", "ascii", "latin1", "iso_8859-1"};
  for (const char* k : kNames)
    if (e == k) return true;
  const auto numbered = [&](std::string_view prefix, int lo, int hi) {
    if (e.rfind(prefix, 0) != 0 || e.size() == prefix.size()) return false;
    int n = 0;
    for (std::size_t i = prefix.size(); i < e.size(); ++i) {
      if (!std::isdigit(static_cast<unsigned char>(e[i])) || e.size() - prefix.size() > 4)
        return false;
      n = 10 * n + (e[i] - '0');
    }
    return n >= lo && n <= hi;
  };
  return numbered("iso-8859-", 1, 16) || numbered("windows-", 1250, 1258);
}

// The checks on a CityGML file's bytes before any XML parser sees them: the encoding (a BOM or
// the XML declaration), no markup declaration anywhere outside comments, CDATA sections,
// processing instructions and attribute values (where XML gives `<!` no meaning), element
// nesting and Building start tags within the limits. Lines are counted for the messages.
// Returns the number of Building start tags.
long long ScanCityGml(std::string_view text, const std::string& path,
                      const CityModelLimits& limits) {
  std::size_t pos = 0;
  if (text.size() >= 3 && std::memcmp(text.data(), "\xEF\xBB\xBF", 3) == 0) pos = 3;  // UTF-8 BOM
  const auto starts = [&](std::size_t at, std::string_view with) {
    return text.substr(at, with.size()) == with;
  };
  // UTF-16 / UTF-32 (with or without a byte order mark) put NUL bytes into the first four;
  // EBCDIC spells "<?xm" as 4C 6F A7 94. Neither can be scanned as bytes.
  const std::string_view head = text.substr(0, 4);
  SKYSWEEP_REQUIRE(head.find('\0') == std::string_view::npos && !starts(0, "\xFE\xFF") &&
                   !starts(0, "\xFF\xFE") && !starts(0, "\x4C\x6F\xA7\x94"))
      << path << ": not UTF-8 (UTF-16, UTF-32 or EBCDIC); save the city model as UTF-8";
  SKYSWEEP_REQUIRE(text.find('\0') == std::string_view::npos)
      << path << ": holds a NUL byte at byte " << text.find('\0') << ", not an XML text";
  if (starts(pos, "<?xml")) {
    const std::size_t end = text.find("?>", pos);
    const std::string_view decl = text.substr(pos, end == std::string_view::npos ? 0 : end - pos);
    const std::size_t at = decl.find("encoding");
    if (at != std::string_view::npos) {
      std::size_t q = decl.find_first_of("\"'", at);
      const std::size_t close = q == std::string_view::npos ? q : decl.find(decl[q], q + 1);
      const std::string name = close == std::string_view::npos
                                   ? std::string(decl.substr(at))
                                   : std::string(decl.substr(q + 1, close - q - 1));
      SKYSWEEP_REQUIRE(AsciiCompatibleEncoding(name))
          << path << ":1: encoding '" << name
          << "' is not read (UTF-8, US-ASCII, ISO-8859-x and windows-125x are)";
    }
  }
  long long line = 1, depth = 0, buildings = 0;
  std::size_t counted = 0;  // lines are counted up to here
  const auto line_at = [&](std::size_t at) {
    line += std::count(text.begin() + counted, text.begin() + at, '\n');
    counted = at;
    return line;
  };
  // Skips to just past `terminator`; false when the text ends first (the parser reports that).
  const auto skip_past = [&](std::string_view terminator) {
    const std::size_t end = text.find(terminator, pos);
    if (end == std::string_view::npos) return false;
    pos = end + terminator.size();
    return true;
  };
  while (true) {
    pos = text.find('<', pos);
    if (pos == std::string_view::npos) break;
    if (starts(pos, "<!--")) {
      pos += 4;
      if (!skip_past("-->")) break;
    } else if (starts(pos, "<![CDATA[")) {
      pos += 9;
      if (!skip_past("]]>")) break;
    } else if (starts(pos, "<!")) {
      std::size_t end = pos + 2;
      while (end < text.size() && end < pos + 24 &&
             std::isalpha(static_cast<unsigned char>(text[end])))
        ++end;
      SKYSWEEP_FAIL() << path << ":" << line_at(pos) << ": a DTD declaration (<!"
                      << text.substr(pos + 2, end - pos - 2)
                      << ") is not allowed in a city model (its entities could read other files "
                         "or expand without bound)";
    } else if (starts(pos, "<?")) {
      pos += 2;
      if (!skip_past("?>")) break;
    } else if (starts(pos, "</")) {
      --depth;
      pos += 2;
      if (!skip_past(">")) break;
    } else {
      // A start tag: its name, then attributes whose quoted values may hold '>' (and '/').
      std::size_t end = pos + 1;
      while (end < text.size() && !std::isspace(static_cast<unsigned char>(text[end])) &&
             text[end] != '>' && text[end] != '/')
        ++end;
      std::string_view name = text.substr(pos + 1, end - pos - 1);
      if (const std::size_t colon = name.rfind(':'); colon != std::string_view::npos)
        name.remove_prefix(colon + 1);
      char quote = 0;
      while (end < text.size() && (quote != 0 || text[end] != '>')) {
        if (quote != 0 && text[end] == quote) {
          quote = 0;
        } else if (quote == 0 && (text[end] == '"' || text[end] == '\'')) {
          quote = text[end];
        }
        ++end;
      }
      if (end >= text.size()) break;
      if (text[end - 1] != '/') {
        ++depth;
        if (depth > limits.max_xml_depth) {
          internal::CheckCityModelLimit(path + ":" + std::to_string(line_at(pos)), depth,
                                        limits.max_xml_depth, "levels of nested elements",
                                        "SKYSWEEP_CITY_MODEL_MAX_XML_DEPTH");
        }
      }
      if (name == "Building") {
        internal::CheckCityModelLimit(path, ++buildings, limits.max_buildings, "buildings",
                                      "SKYSWEEP_CITY_MODEL_MAX_BUILDINGS");
      }
      pos = end + 1;
    }
  }
  return buildings;
}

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

CityModel ReadCityModelCityGml(const std::string& path, const CityTransform& transform,
                               const CityModelLimits& limits) {
  std::string bytes = internal::ReadCityModelFile(path, limits);
  ScanCityGml(bytes, path, limits);
  MemoryStreamBuf buffer(bytes);
  std::istream stream(&buffer);
  citygml::ParserParams params;
  params.tesselate = true;
  params.optimize = false;
  auto logger = std::make_shared<FirstErrorLogger>();
  std::shared_ptr<const citygml::CityModel> city;
  try {
    city = citygml::load(stream, params, logger);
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
  long long vertices = 0, faces = 0;
  for (const auto& root : city->getRootCityObjects()) {
    if (root->getType() != citygml::CityObject::CityObjectsType::COT_Building) continue;
    CityBuilding b;
    b.id = root->getId();
    SKYSWEEP_REQUIRE(!b.id.empty()) << path << ": a bldg:Building without gml:id";
    SKYSWEEP_REQUIRE(seen.emplace(b.id, 1).second)
        << path << ": gml:id '" << b.id << "' appears twice";
    AddCityObject(*root, path, &b);
    SKYSWEEP_REQUIRE(!b.triangles.empty()) << path << ": building '" << b.id << "' has no polygons";
    vertices += static_cast<long long>(b.vertices.size());
    faces += static_cast<long long>(b.triangles.size());
    internal::CheckCityModelLimit(path, vertices, limits.max_vertices, "vertices",
                                  "SKYSWEEP_CITY_MODEL_MAX_VERTICES");
    internal::CheckCityModelLimit(path, faces, limits.max_faces, "triangles",
                                  "SKYSWEEP_CITY_MODEL_MAX_FACES");
    buildings.push_back(std::move(b));
  }
  SKYSWEEP_REQUIRE(!buildings.empty()) << path << ": no bldg:Building";
  return MakeCityModel(std::move(buildings), transform, path);
}

}  // namespace skysweep::change
