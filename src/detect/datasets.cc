// Detection data readers: COCO JSON, Pascal VOC XML (pugixml), Cityscapes gtFine polygons
// -> building boxes (as Ruf et al. 2018 did), and box CSVs over image regions. See datasets.h.
#include "skysweep/detect/datasets.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <pugixml.hpp>
#include <sstream>

#include "skysweep/core/error.h"
#include "skysweep/core/json_checked.h"
#include "skysweep/io/image_io.h"

namespace skysweep::detect {
namespace fs = std::filesystem;

namespace {

std::string ReadText(const std::string& path) { return ReadFileToString(path); }

nlohmann::json ReadJson(const std::string& path) {
  return ::skysweep::internal::ParseJson(ReadText(path), path);
}

bool Wanted(const std::vector<std::string>& filter, const std::string& name) {
  return filter.empty() || std::find(filter.begin(), filter.end(), name) != filter.end();
}

// Keeps boxes with positive clipped area.
void AddClipped(DetectionSample* s, Roi box, bool ignore) {
  box = box.Clipped(s->width, s->height);
  if (box.empty()) return;
  s->boxes.push_back(box);
  s->ignore.push_back(ignore);
}

// Side length limit of annotated images (OpenCV's own decoder limit): sizes are checked before
// anything is sized from them.
constexpr long long kMaxImageSide = 1 << 20;
// Ids and flags: integers exactly representable in double (JSON's number type).
constexpr long long kMaxJsonId = 1LL << 53;

// A JSON number that must be an integer in [lo, hi]; integral floats (640.0) are accepted. The
// range is checked in double before any conversion (casting an out-of-range double is undefined).
long long JsonInteger(const nlohmann::json& v, const std::string& where, long long lo,
                      long long hi) {
  if (v.is_number_unsigned()) {
    const auto u = v.get<std::uint64_t>();
    SKYSWEEP_REQUIRE(u <= static_cast<std::uint64_t>(hi) && static_cast<long long>(u) >= lo)
        << where << " " << u << " is outside " << lo << ".." << hi;
    return static_cast<long long>(u);
  }
  if (v.is_number_integer()) {
    const auto n = v.get<long long>();
    SKYSWEEP_REQUIRE(n >= lo && n <= hi) << where << " " << n << " is outside " << lo << ".." << hi;
    return n;
  }
  SKYSWEEP_REQUIRE(v.is_number_float()) << where << " must be an integer, is " << v.type_name();
  const double d = v.get<double>();
  SKYSWEEP_REQUIRE(std::isfinite(d) && d == std::floor(d) && d >= static_cast<double>(lo) &&
                   d <= static_cast<double>(hi))
      << where << " " << d << " is not an integer in " << lo << ".." << hi;
  return static_cast<long long>(d);
}

double JsonNumber(const nlohmann::json& v, const std::string& where) {
  SKYSWEEP_REQUIRE(v.is_number()) << where << " must be a number, is " << v.type_name();
  return v.get<double>();
}

// Optional integer field (default when absent).
long long JsonIntegerOr(const nlohmann::json& obj, const char* key, long long fallback,
                        const std::string& where) {
  const auto it = obj.find(key);
  if (it == obj.end()) return fallback;
  return JsonInteger(*it, where + "." + key, -kMaxJsonId, kMaxJsonId);
}

int JsonImageSide(const nlohmann::json& v, const std::string& where) {
  return static_cast<int>(JsonInteger(v, where, 1, kMaxImageSide));
}

// Runs a JSON reader; a type error that no explicit check caught still names the file.
template <typename F>
auto WithJsonErrors(const std::string& path, F&& read) {
  try {
    return read();
  } catch (const nlohmann::json::exception& e) {
    SKYSWEEP_FAIL() << path << ": unexpected JSON content (" << e.what() << ")";
  }
}

double ParseNumber(const std::string& text, const std::string& where) {
  try {
    std::size_t used = 0;
    const double v = std::stod(text, &used);
    if (used == text.size() && std::isfinite(v)) return v;
  } catch (...) {
  }
  SKYSWEEP_FAIL() << where << ": expected a number, got '" << text << "'";
}

// An image side from text: an integer in 1..kMaxImageSide, checked before the cast.
int ParseImageSide(const std::string& text, const std::string& where) {
  const double v = ParseNumber(text, where);
  SKYSWEEP_REQUIRE(v == std::floor(v) && v >= 1 && v <= static_cast<double>(kMaxImageSide))
      << where << ": " << text << " is not an image size in 1.." << kMaxImageSide;
  return static_cast<int>(v);
}

// COCO "segmentation" polygons [[x0, y0, x1, y1, ...], ...] (pixel (0, 0) covers [0, 1)^2, as
// our coordinates); polygons of fewer than 3 vertices are skipped. Run-length encoded masks (an
// object, used for crowds) give no outline.
std::vector<Polygon> CocoPolygons(const nlohmann::json& seg, const std::string& where) {
  std::vector<Polygon> outline;
  if (!seg.is_array()) return outline;
  for (std::size_t k = 0; k < seg.size(); ++k) {
    const std::string at = where + ".segmentation[" + std::to_string(k) + "]";
    SKYSWEEP_REQUIRE(seg[k].is_array()) << at << " must be an array [x0, y0, x1, y1, ...]";
    Polygon p;
    for (std::size_t i = 0; i + 1 < seg[k].size(); i += 2)
      p.push_back({JsonNumber(seg[k][i], at), JsonNumber(seg[k][i + 1], at)});
    for (const auto& v : p)
      SKYSWEEP_REQUIRE(std::isfinite(v[0]) && std::isfinite(v[1])) << at << ": non-finite vertex";
    if (p.size() >= 3) outline.push_back(std::move(p));
  }
  return outline;
}

}  // namespace

std::vector<DetectionSample> ReadCocoDataset(const std::string& json_path,
                                             const std::string& images_dir,
                                             const std::vector<std::string>& category_names) {
  const nlohmann::json j = ReadJson(json_path);
  return WithJsonErrors(json_path, [&] {
    SKYSWEEP_REQUIRE(j.is_object() && j.contains("images") && j["images"].is_array())
        << json_path << ": missing \"images\" array";
    const std::string dir =
        images_dir.empty() ? fs::path(json_path).parent_path().string() : images_dir;
    std::map<long long, std::string> categories;
    if (j.contains("categories")) {
      SKYSWEEP_REQUIRE(j["categories"].is_array())
          << json_path << ": \"categories\" must be an array";
      for (std::size_t i = 0; i < j["categories"].size(); ++i) {
        const auto& c = j["categories"][i];
        const std::string where = json_path + ": categories[" + std::to_string(i) + "]";
        SKYSWEEP_REQUIRE(c.is_object()) << where << " must be an object";
        categories[JsonIntegerOr(c, "id", 0, where)] = c.value("name", std::string());
      }
    }
    std::vector<DetectionSample> samples;
    std::map<long long, std::size_t> by_id;
    for (std::size_t i = 0; i < j["images"].size(); ++i) {
      const auto& im = j["images"][i];
      const std::string where = json_path + ": images[" + std::to_string(i) + "]";
      SKYSWEEP_REQUIRE(im.is_object() && im.contains("id") && im.contains("file_name") &&
                       im.contains("width") && im.contains("height"))
          << where << " needs id, file_name, width, height";
      SKYSWEEP_REQUIRE(im["file_name"].is_string()) << where << ".file_name must be a string";
      DetectionSample s;
      s.image_path = (fs::path(dir) / im["file_name"].get<std::string>()).string();
      s.width = JsonImageSide(im["width"], where + ".width");
      s.height = JsonImageSide(im["height"], where + ".height");
      by_id[JsonInteger(im["id"], where + ".id", -kMaxJsonId, kMaxJsonId)] = samples.size();
      samples.push_back(std::move(s));
    }
    if (j.contains("annotations")) {
      const auto& anns = j["annotations"];
      SKYSWEEP_REQUIRE(anns.is_array()) << json_path << ": \"annotations\" must be an array";
      for (std::size_t i = 0; i < anns.size(); ++i) {
        const auto& a = anns[i];
        const std::string where = json_path + ": annotations[" + std::to_string(i) + "]";
        SKYSWEEP_REQUIRE(a.is_object() && a.contains("image_id") && a.contains("bbox") &&
                         a["bbox"].is_array() && a["bbox"].size() == 4)
            << where << " needs image_id and bbox [x, y, w, h]";
        const auto it =
            by_id.find(JsonInteger(a["image_id"], where + ".image_id", -kMaxJsonId, kMaxJsonId));
        SKYSWEEP_REQUIRE(it != by_id.end())
            << where << ".image_id " << a["image_id"] << " is not in images";
        if (!category_names.empty()) {
          const auto c = categories.find(JsonIntegerOr(a, "category_id", 0, where));
          if (c == categories.end() || !Wanted(category_names, c->second)) continue;
        }
        const auto& b = a["bbox"];
        const std::string wb = where + ".bbox";
        Roi r;
        r.x0 = JsonNumber(b[0], wb + "[0]");
        r.y0 = JsonNumber(b[1], wb + "[1]");
        const double w = JsonNumber(b[2], wb + "[2]"), h = JsonNumber(b[3], wb + "[3]");
        r.x1 = r.x0 + w;
        r.y1 = r.y0 + h;
        SKYSWEEP_REQUIRE(r.IsFinite() && w >= 0 && h >= 0) << wb << " is invalid";
        const bool ignore =
            JsonIntegerOr(a, "iscrowd", 0, where) != 0 || JsonIntegerOr(a, "ignore", 0, where) != 0;
        if (a.contains("segmentation")) r.outline = CocoPolygons(a["segmentation"], where);
        AddClipped(&samples[it->second], r, ignore);
      }
    }
    return samples;
  });
}

DetectionSample ReadVocAnnotation(const std::string& xml_path, const std::string& images_dir,
                                  const std::vector<std::string>& class_names) {
  const std::string text = ReadText(xml_path);
  // pugixml parses without recursion (any nesting depth) and skips comments, declarations and
  // DOCTYPE; VOC needs elements and their text only.
  pugi::xml_document doc;
  const pugi::xml_parse_result parsed = doc.load_buffer(
      text.data(), text.size(), pugi::parse_default | pugi::parse_trim_pcdata, pugi::encoding_utf8);
  if (!parsed) {
    const auto offset = static_cast<std::size_t>(std::max<std::ptrdiff_t>(parsed.offset, 0));
    const auto line =
        1 + std::count(text.begin(), text.begin() + std::min(offset, text.size()), '\n');
    SKYSWEEP_FAIL() << xml_path << ":" << line << ": XML: " << parsed.description();
  }
  const pugi::xml_node root = doc.document_element();
  SKYSWEEP_REQUIRE(std::strcmp(root.name(), "annotation") == 0)
      << xml_path << ": root element is <" << root.name() << ">, expected <annotation>";
  DetectionSample s;
  const std::string filename = root.child("filename").text().get();
  SKYSWEEP_REQUIRE(!filename.empty()) << xml_path << ": missing <filename>";
  s.image_path = (fs::path(images_dir) / filename).string();
  const pugi::xml_node size = root.child("size");
  SKYSWEEP_REQUIRE(size) << xml_path << ": missing <size>";
  s.width = ParseImageSide(size.child("width").text().get(), xml_path + ": <size><width>");
  s.height = ParseImageSide(size.child("height").text().get(), xml_path + ": <size><height>");
  for (const pugi::xml_node c : root.children("object")) {
    if (!Wanted(class_names, c.child("name").text().get())) continue;
    const pugi::xml_node bb = c.child("bndbox");
    SKYSWEEP_REQUIRE(bb) << xml_path << ": <object> without <bndbox>";
    const auto coordinate = [&](const char* name) {
      return ParseNumber(bb.child(name).text().get(), xml_path + ": <" + name + ">");
    };
    Roi r;
    r.x0 = coordinate("xmin") - 1.0;
    r.y0 = coordinate("ymin") - 1.0;
    r.x1 = coordinate("xmax");
    r.y1 = coordinate("ymax");
    const std::string difficult = c.child("difficult").text().get();
    AddClipped(&s, r, !difficult.empty() && difficult != "0");
  }
  return s;
}

std::vector<DetectionSample> ReadVocDataset(const std::string& annotations_dir,
                                            const std::string& images_dir,
                                            const std::vector<std::string>& class_names) {
  SKYSWEEP_REQUIRE(fs::is_directory(annotations_dir)) << annotations_dir << ": not a directory";
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(annotations_dir))
    if (e.path().extension() == ".xml") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  std::vector<DetectionSample> out;
  for (const auto& f : files) out.push_back(ReadVocAnnotation(f, images_dir, class_names));
  return out;
}

DetectionSample ReadCityscapesPolygons(const std::string& json_path, const std::string& image_path,
                                       const std::vector<std::string>& labels) {
  const nlohmann::json j = ReadJson(json_path);
  return WithJsonErrors(json_path, [&] {
    SKYSWEEP_REQUIRE(j.is_object() && j.contains("imgWidth") && j.contains("imgHeight") &&
                     j.contains("objects"))
        << json_path << ": needs imgWidth, imgHeight, objects";
    SKYSWEEP_REQUIRE(j["objects"].is_array()) << json_path << ": \"objects\" must be an array";
    DetectionSample s;
    s.image_path = image_path;
    s.width = JsonImageSide(j["imgWidth"], json_path + ": imgWidth");
    s.height = JsonImageSide(j["imgHeight"], json_path + ": imgHeight");
    for (std::size_t i = 0; i < j["objects"].size(); ++i) {
      const auto& o = j["objects"][i];
      const std::string where = json_path + ": objects[" + std::to_string(i) + "]";
      SKYSWEEP_REQUIRE(o.is_object()) << where << " must be an object";
      std::string label = o.value("label", std::string());
      bool group = false;
      if (label.size() > 5 && label.compare(label.size() - 5, 5, "group") == 0) {
        label.resize(label.size() - 5);
        group = true;
      }
      if (!Wanted(labels, label)) continue;
      SKYSWEEP_REQUIRE(o.contains("polygon") && o["polygon"].is_array() && !o["polygon"].empty())
          << where << " has no polygon";
      Roi r{1e30, 1e30, -1e30, -1e30};
      Polygon outline;
      for (const auto& p : o["polygon"]) {
        SKYSWEEP_REQUIRE(p.is_array() && p.size() == 2)
            << where << ".polygon: a vertex is not [x, y]";
        const double x = JsonNumber(p[0], where + ".polygon x"),
                     y = JsonNumber(p[1], where + ".polygon y");
        r.x0 = std::min(r.x0, x);
        r.y0 = std::min(r.y0, y);
        // Polygon vertices are pixel indices: the covered pixel extends to x + 1.
        r.x1 = std::max(r.x1, x + 1);
        r.y1 = std::max(r.y1, y + 1);
        outline.push_back({x + 0.5, y + 0.5});  // through the vertex pixels' centres
      }
      if (outline.size() >= 3) r.outline = {std::move(outline)};
      AddClipped(&s, r, group);
    }
    return s;
  });
}

std::vector<DetectionSample> ReadCityscapesDataset(const std::string& gtfine_dir,
                                                   const std::string& images_dir,
                                                   const std::vector<std::string>& labels) {
  SKYSWEEP_REQUIRE(fs::is_directory(gtfine_dir)) << gtfine_dir << ": not a directory";
  const std::string kSuffix = "_gtFine_polygons.json";
  std::vector<std::pair<std::string, std::string>> files;  // json, image
  for (const auto& e : fs::recursive_directory_iterator(gtfine_dir)) {
    const std::string name = e.path().filename().string();
    if (name.size() <= kSuffix.size() ||
        name.compare(name.size() - kSuffix.size(), kSuffix.size(), kSuffix) != 0)
      continue;
    const std::string stem = name.substr(0, name.size() - kSuffix.size());
    const std::string city = e.path().parent_path().filename().string();
    files.emplace_back(e.path().string(),
                       (fs::path(images_dir) / city / (stem + "_leftImg8bit.png")).string());
  }
  std::sort(files.begin(), files.end());
  std::vector<DetectionSample> out;
  for (const auto& [json, image] : files)
    out.push_back(ReadCityscapesPolygons(json, image, labels));
  return out;
}

std::vector<DetectionSample> ReadBoxCsvRegions(const std::string& csv_path,
                                               const std::string& image_path,
                                               const std::vector<PixelRect>& regions,
                                               double min_area) {
  std::ifstream in(csv_path);
  SKYSWEEP_REQUIRE(in.good()) << csv_path << ": cannot open";
  std::string line;
  SKYSWEEP_REQUIRE(static_cast<bool>(std::getline(in, line))) << csv_path << ": empty";
  auto split = [](const std::string& l) {
    std::vector<std::string> f;
    std::stringstream ss(l);
    std::string x;
    while (std::getline(ss, x, ',')) {
      while (!x.empty() && (x.back() == '\r' || x.back() == ' ')) x.pop_back();
      f.push_back(x);
    }
    return f;
  };
  const auto header = split(line);
  auto col = [&](const std::string& n) {
    const auto it = std::find(header.begin(), header.end(), n);
    return it == header.end() ? -1 : static_cast<int>(it - header.begin());
  };
  const int cx0 = col("xmin"), cy0 = col("ymin"), cx1 = col("xmax"), cy1 = col("ymax"),
            carea = col("area_px");
  SKYSWEEP_REQUIRE(cx0 >= 0 && cy0 >= 0 && cx1 >= 0 && cy1 >= 0)
      << csv_path << ":1: header needs xmin,ymin,xmax,ymax columns";
  std::vector<DetectionSample> out;
  for (const PixelRect& r : regions) {
    SKYSWEEP_REQUIRE(!r.empty()) << csv_path << ": empty region";
    DetectionSample s;
    s.image_path = image_path;
    s.crop = r;
    s.width = r.width();
    s.height = r.height();
    out.push_back(s);
  }
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line == "\r") continue;
    const auto f = split(line);
    const std::string where = csv_path + ":" + std::to_string(line_no);
    SKYSWEEP_REQUIRE(static_cast<int>(f.size()) > std::max({cx0, cy0, cx1, cy1, carea}))
        << where << ": too few fields";
    Roi b{ParseNumber(f[cx0], where), ParseNumber(f[cy0], where), ParseNumber(f[cx1], where),
          ParseNumber(f[cy1], where)};
    if (carea >= 0 && ParseNumber(f[carea], where) < min_area) continue;
    const double cx = 0.5 * (b.x0 + b.x1), cy = 0.5 * (b.y0 + b.y1);
    for (std::size_t k = 0; k < regions.size(); ++k) {
      const PixelRect& r = regions[k];
      if (cx < r.x0 || cx >= r.x1 || cy < r.y0 || cy >= r.y1) continue;
      Roi local{b.x0 - r.x0, b.y0 - r.y0, b.x1 - r.x0, b.y1 - r.y0};
      local = local.Clipped(r.width(), r.height());
      if (local.area() >= min_area) {
        out[k].boxes.push_back(local);
        out[k].ignore.push_back(false);
      }
      break;
    }
  }
  return out;
}

std::string SamplesToCocoJson(const std::vector<DetectionSample>& samples) {
  nlohmann::json j;
  j["images"] = nlohmann::json::array();
  j["annotations"] = nlohmann::json::array();
  j["categories"] = {{{"id", 1}, {"name", "building"}}};
  int ann_id = 1;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const auto& s = samples[i];
    j["images"].push_back({{"id", i + 1},
                           {"file_name", fs::path(s.image_path).filename().string()},
                           {"width", s.width},
                           {"height", s.height}});
    for (std::size_t k = 0; k < s.boxes.size(); ++k) {
      const Roi& b = s.boxes[k];
      const bool ign = k < s.ignore.size() && s.ignore[k];
      nlohmann::json a = {{"id", ann_id++},   {"image_id", i + 1},
                          {"category_id", 1}, {"bbox", {b.x0, b.y0, b.width(), b.height()}},
                          {"area", b.area()}, {"iscrowd", ign ? 1 : 0}};
      if (!b.outline.empty()) {
        nlohmann::json seg = nlohmann::json::array();
        for (const Polygon& p : b.outline) {
          nlohmann::json flat = nlohmann::json::array();
          for (const auto& v : p) flat.push_back(v[0]), flat.push_back(v[1]);
          seg.push_back(std::move(flat));
        }
        a["segmentation"] = std::move(seg);
      }
      j["annotations"].push_back(std::move(a));
    }
  }
  return j.dump(1) + "\n";
}

}  // namespace skysweep::detect
