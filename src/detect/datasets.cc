// Detection data readers: COCO JSON, Pascal VOC XML (with a minimal XML element parser: elements,
// text, comments, declarations; no DTDs/namespaces, enough for VOC), Cityscapes gtFine polygons
// -> building boxes (as Ruf et al. 2018 did), and box CSVs over image regions. See datasets.h.
#include "skysweep/detect/datasets.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "skysweep/core/error.h"

namespace skysweep::detect {
namespace fs = std::filesystem;

namespace {

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  SKYSWEEP_REQUIRE(in.good()) << path << ": cannot open";
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

nlohmann::json ReadJson(const std::string& path) {
  const std::string text = ReadText(path);
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    SKYSWEEP_FAIL() << path << ": invalid JSON: " << e.what();
  }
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

// ---- minimal XML --------------------------------------------------------------------------
struct XmlNode {
  std::string name, text;
  std::vector<std::unique_ptr<XmlNode>> children;
  const XmlNode* Child(const std::string& n) const {
    for (const auto& c : children) if (c->name == n) return c.get();
    return nullptr;
  }
  std::string ChildText(const std::string& n) const {
    const XmlNode* c = Child(n);
    return c ? c->text : std::string();
  }
};

class XmlParser {
 public:
  XmlParser(const std::string& text, const std::string& source) : s_(text), source_(source) {}
  std::unique_ptr<XmlNode> Parse() {
    SkipMisc();
    auto root = ParseElement();
    return root;
  }

 private:
  [[noreturn]] void Fail(const std::string& what) const {
    const int line = 1 + static_cast<int>(std::count(s_.begin(), s_.begin() + std::min(pos_, s_.size()), '\n'));
    SKYSWEEP_FAIL() << source_ << ":" << line << ": XML: " << what;
  }
  bool StartsWith(const char* p) const { return s_.compare(pos_, std::strlen(p), p) == 0; }
  void SkipSpace() { while (pos_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[pos_]))) ++pos_; }
  void SkipUntil(const char* end) {
    const std::size_t e = s_.find(end, pos_);
    if (e == std::string::npos) Fail(std::string("missing '") + end + "'");
    pos_ = e + std::strlen(end);
  }
  void SkipMisc() {
    for (;;) {
      SkipSpace();
      if (StartsWith("<?")) SkipUntil("?>");
      else if (StartsWith("<!--")) SkipUntil("-->");
      else if (StartsWith("<!")) SkipUntil(">");
      else return;
    }
  }
  static std::string Unescape(const std::string& t) {
    std::string out;
    for (std::size_t i = 0; i < t.size(); ++i) {
      if (t[i] == '&') {
        static const std::pair<const char*, char> kEnt[] = {{"&lt;", '<'}, {"&gt;", '>'}, {"&amp;", '&'}, {"&quot;", '"'}, {"&apos;", '\''}};
        bool done = false;
        for (const auto& [e, c] : kEnt) {
          if (t.compare(i, std::strlen(e), e) == 0) { out += c; i += std::strlen(e) - 1; done = true; break; }
        }
        if (!done) out += '&';
      } else {
        out += t[i];
      }
    }
    return out;
  }
  std::unique_ptr<XmlNode> ParseElement() {
    if (pos_ >= s_.size() || s_[pos_] != '<') Fail("expected '<'");
    ++pos_;
    auto node = std::make_unique<XmlNode>();
    while (pos_ < s_.size() && !std::isspace(static_cast<unsigned char>(s_[pos_])) && s_[pos_] != '>' && s_[pos_] != '/')
      node->name += s_[pos_++];
    if (node->name.empty()) Fail("empty element name");
    // Attributes are skipped (VOC has none that matter); honour quoted '>'.
    while (pos_ < s_.size() && s_[pos_] != '>') {
      if (s_[pos_] == '"' || s_[pos_] == '\'') { const char q = s_[pos_++]; while (pos_ < s_.size() && s_[pos_] != q) ++pos_; }
      if (s_[pos_] == '/' && pos_ + 1 < s_.size() && s_[pos_ + 1] == '>') { pos_ += 2; return node; }
      ++pos_;
    }
    if (pos_ >= s_.size()) Fail("unterminated tag <" + node->name);
    ++pos_;
    std::string text;
    for (;;) {
      if (pos_ >= s_.size()) Fail("missing </" + node->name + ">");
      if (StartsWith("<!--")) { SkipUntil("-->"); continue; }
      if (StartsWith("<![CDATA[")) { pos_ += 9; const std::size_t e = s_.find("]]>", pos_); if (e == std::string::npos) Fail("unterminated CDATA"); text += s_.substr(pos_, e - pos_); pos_ = e + 3; continue; }
      if (StartsWith("</")) {
        pos_ += 2;
        const std::size_t e = s_.find('>', pos_);
        if (e == std::string::npos) Fail("unterminated closing tag");
        std::string close = s_.substr(pos_, e - pos_);
        while (!close.empty() && std::isspace(static_cast<unsigned char>(close.back()))) close.pop_back();
        if (close != node->name) Fail("</" + close + "> closes <" + node->name + ">");
        pos_ = e + 1;
        break;
      }
      if (s_[pos_] == '<') { node->children.push_back(ParseElement()); continue; }
      text += s_[pos_++];
    }
    const auto b = text.find_first_not_of(" \t\r\n");
    const auto e = text.find_last_not_of(" \t\r\n");
    node->text = b == std::string::npos ? "" : Unescape(text.substr(b, e - b + 1));
    return node;
  }

  const std::string& s_;
  std::string source_;
  std::size_t pos_ = 0;
};

double ParseNumber(const std::string& text, const std::string& where) {
  try {
    std::size_t used = 0;
    const double v = std::stod(text, &used);
    if (used == text.size() && std::isfinite(v)) return v;
  } catch (...) {
  }
  SKYSWEEP_FAIL() << where << ": expected a number, got '" << text << "'";
}

}  // namespace

std::vector<DetectionSample> ReadCocoDataset(const std::string& json_path, const std::string& images_dir,
                                             const std::vector<std::string>& category_names) {
  const nlohmann::json j = ReadJson(json_path);
  SKYSWEEP_REQUIRE(j.is_object() && j.contains("images") && j["images"].is_array())
      << json_path << ": missing \"images\" array";
  const std::string dir = images_dir.empty() ? fs::path(json_path).parent_path().string() : images_dir;
  std::map<long long, std::string> categories;
  if (j.contains("categories"))
    for (const auto& c : j["categories"]) categories[c.value("id", 0LL)] = c.value("name", std::string());
  std::vector<DetectionSample> samples;
  std::map<long long, std::size_t> by_id;
  for (std::size_t i = 0; i < j["images"].size(); ++i) {
    const auto& im = j["images"][i];
    SKYSWEEP_REQUIRE(im.contains("id") && im.contains("file_name") && im.contains("width") && im.contains("height"))
        << json_path << ": images[" << i << "] needs id, file_name, width, height";
    DetectionSample s;
    s.image_path = (fs::path(dir) / im["file_name"].get<std::string>()).string();
    s.width = im["width"].get<int>();
    s.height = im["height"].get<int>();
    SKYSWEEP_REQUIRE(s.width > 0 && s.height > 0) << json_path << ": images[" << i << "] has size " << s.width << "x" << s.height;
    by_id[im["id"].get<long long>()] = samples.size();
    samples.push_back(std::move(s));
  }
  if (j.contains("annotations")) {
    const auto& anns = j["annotations"];
    for (std::size_t i = 0; i < anns.size(); ++i) {
      const auto& a = anns[i];
      SKYSWEEP_REQUIRE(a.contains("image_id") && a.contains("bbox") && a["bbox"].is_array() && a["bbox"].size() == 4)
          << json_path << ": annotations[" << i << "] needs image_id and bbox [x, y, w, h]";
      const auto it = by_id.find(a["image_id"].get<long long>());
      SKYSWEEP_REQUIRE(it != by_id.end()) << json_path << ": annotations[" << i << "].image_id "
                                          << a["image_id"] << " is not in images";
      if (!category_names.empty()) {
        const auto c = categories.find(a.value("category_id", 0LL));
        if (c == categories.end() || !Wanted(category_names, c->second)) continue;
      }
      const auto& b = a["bbox"];
      Roi r;
      r.x0 = b[0].get<double>();
      r.y0 = b[1].get<double>();
      r.x1 = r.x0 + b[2].get<double>();
      r.y1 = r.y0 + b[3].get<double>();
      SKYSWEEP_REQUIRE(r.IsFinite() && b[2].get<double>() >= 0 && b[3].get<double>() >= 0)
          << json_path << ": annotations[" << i << "].bbox is invalid";
      const bool ignore = a.value("iscrowd", 0) != 0 || a.value("ignore", 0) != 0;
      AddClipped(&samples[it->second], r, ignore);
    }
  }
  return samples;
}

DetectionSample ReadVocAnnotation(const std::string& xml_path, const std::string& images_dir,
                                  const std::vector<std::string>& class_names) {
  const std::string text = ReadText(xml_path);
  XmlParser parser(text, xml_path);
  const auto root = parser.Parse();
  SKYSWEEP_REQUIRE(root->name == "annotation") << xml_path << ": root element is <" << root->name << ">, expected <annotation>";
  DetectionSample s;
  const std::string filename = root->ChildText("filename");
  SKYSWEEP_REQUIRE(!filename.empty()) << xml_path << ": missing <filename>";
  s.image_path = (fs::path(images_dir) / filename).string();
  const XmlNode* size = root->Child("size");
  SKYSWEEP_REQUIRE(size != nullptr) << xml_path << ": missing <size>";
  s.width = static_cast<int>(ParseNumber(size->ChildText("width"), xml_path + ": <size><width>"));
  s.height = static_cast<int>(ParseNumber(size->ChildText("height"), xml_path + ": <size><height>"));
  SKYSWEEP_REQUIRE(s.width > 0 && s.height > 0) << xml_path << ": <size> is " << s.width << "x" << s.height;
  for (const auto& c : root->children) {
    if (c->name != "object") continue;
    if (!Wanted(class_names, c->ChildText("name"))) continue;
    const XmlNode* bb = c->Child("bndbox");
    SKYSWEEP_REQUIRE(bb != nullptr) << xml_path << ": <object> without <bndbox>";
    Roi r;
    r.x0 = ParseNumber(bb->ChildText("xmin"), xml_path + ": <xmin>") - 1.0;
    r.y0 = ParseNumber(bb->ChildText("ymin"), xml_path + ": <ymin>") - 1.0;
    r.x1 = ParseNumber(bb->ChildText("xmax"), xml_path + ": <xmax>");
    r.y1 = ParseNumber(bb->ChildText("ymax"), xml_path + ": <ymax>");
    const std::string difficult = c->ChildText("difficult");
    AddClipped(&s, r, !difficult.empty() && difficult != "0");
  }
  return s;
}

std::vector<DetectionSample> ReadVocDataset(const std::string& annotations_dir, const std::string& images_dir,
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
  SKYSWEEP_REQUIRE(j.contains("imgWidth") && j.contains("imgHeight") && j.contains("objects"))
      << json_path << ": needs imgWidth, imgHeight, objects";
  DetectionSample s;
  s.image_path = image_path;
  s.width = j["imgWidth"].get<int>();
  s.height = j["imgHeight"].get<int>();
  for (std::size_t i = 0; i < j["objects"].size(); ++i) {
    const auto& o = j["objects"][i];
    std::string label = o.value("label", std::string());
    bool group = false;
    if (label.size() > 5 && label.compare(label.size() - 5, 5, "group") == 0) {
      label.resize(label.size() - 5);
      group = true;
    }
    if (!Wanted(labels, label)) continue;
    SKYSWEEP_REQUIRE(o.contains("polygon") && o["polygon"].is_array() && !o["polygon"].empty())
        << json_path << ": objects[" << i << "] has no polygon";
    Roi r{1e30, 1e30, -1e30, -1e30};
    for (const auto& p : o["polygon"]) {
      const double x = p.at(0).get<double>(), y = p.at(1).get<double>();
      r.x0 = std::min(r.x0, x);
      r.y0 = std::min(r.y0, y);
      // Polygon vertices are pixel indices: the covered pixel extends to x + 1.
      r.x1 = std::max(r.x1, x + 1);
      r.y1 = std::max(r.y1, y + 1);
    }
    AddClipped(&s, r, group);
  }
  return s;
}

std::vector<DetectionSample> ReadCityscapesDataset(const std::string& gtfine_dir, const std::string& images_dir,
                                                   const std::vector<std::string>& labels) {
  SKYSWEEP_REQUIRE(fs::is_directory(gtfine_dir)) << gtfine_dir << ": not a directory";
  const std::string kSuffix = "_gtFine_polygons.json";
  std::vector<std::pair<std::string, std::string>> files;  // json, image
  for (const auto& e : fs::recursive_directory_iterator(gtfine_dir)) {
    const std::string name = e.path().filename().string();
    if (name.size() <= kSuffix.size() || name.compare(name.size() - kSuffix.size(), kSuffix.size(), kSuffix) != 0) continue;
    const std::string stem = name.substr(0, name.size() - kSuffix.size());
    const std::string city = e.path().parent_path().filename().string();
    files.emplace_back(e.path().string(), (fs::path(images_dir) / city / (stem + "_leftImg8bit.png")).string());
  }
  std::sort(files.begin(), files.end());
  std::vector<DetectionSample> out;
  for (const auto& [json, image] : files) out.push_back(ReadCityscapesPolygons(json, image, labels));
  return out;
}

std::vector<DetectionSample> ReadBoxCsvRegions(const std::string& csv_path, const std::string& image_path,
                                               const std::vector<PixelRect>& regions, double min_area) {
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
  const int cx0 = col("xmin"), cy0 = col("ymin"), cx1 = col("xmax"), cy1 = col("ymax"), carea = col("area_px");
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
    Roi b{ParseNumber(f[cx0], where), ParseNumber(f[cy0], where), ParseNumber(f[cx1], where), ParseNumber(f[cy1], where)};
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
    j["images"].push_back({{"id", i + 1}, {"file_name", fs::path(s.image_path).filename().string()},
                           {"width", s.width}, {"height", s.height}});
    for (std::size_t k = 0; k < s.boxes.size(); ++k) {
      const Roi& b = s.boxes[k];
      const bool ign = k < s.ignore.size() && s.ignore[k];
      j["annotations"].push_back({{"id", ann_id++}, {"image_id", i + 1}, {"category_id", 1},
                                  {"bbox", {b.x0, b.y0, b.width(), b.height()}},
                                  {"area", b.area()}, {"iscrowd", ign ? 1 : 0}});
    }
  }
  return j.dump(1) + "\n";
}

}  // namespace skysweep::detect
