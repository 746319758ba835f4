// COLMAP sparse models (cameras, images, points3D) in COLMAP's text and binary layouts
// (colmap/src/colmap/scene/reconstruction_io.cc). Deviation: only PINHOLE and SIMPLE_PINHOLE
// cameras are accepted; distortion models are rejected (undistort first), see sparse_model.h.
#include "skysweep/io/sparse_model.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>

#include "skysweep/core/error.h"
#include "skysweep/io/image_io.h"

namespace skysweep {
namespace fs = std::filesystem;
namespace {

// COLMAP camera model ids and parameter counts (colmap/src/colmap/sensor/models.h).
struct CameraModelSpec {
  int id;
  const char* name;
  int num_params;
};
constexpr std::array<CameraModelSpec, 11> kModels = {{
    {0, "SIMPLE_PINHOLE", 3},
    {1, "PINHOLE", 4},
    {2, "SIMPLE_RADIAL", 4},
    {3, "RADIAL", 5},
    {4, "OPENCV", 8},
    {5, "OPENCV_FISHEYE", 8},
    {6, "FULL_OPENCV", 12},
    {7, "FOV", 5},
    {8, "SIMPLE_RADIAL_FISHEYE", 4},
    {9, "RADIAL_FISHEYE", 5},
    {10, "THIN_PRISM_FISHEYE", 12},
}};

const CameraModelSpec* FindModel(const std::string& name) {
  for (const CameraModelSpec& m : kModels) {
    if (name == m.name) return &m;
  }
  return nullptr;
}
const CameraModelSpec* FindModel(int id) {
  for (const CameraModelSpec& m : kModels) {
    if (id == m.id) return &m;
  }
  return nullptr;
}

// Checks a camera read from `where` ("file:line" or "file: byte offset N").
void ValidateCamera(const ColmapCamera& cam, const std::string& where) {
  const CameraModelSpec* info = FindModel(cam.model);
  SKYSWEEP_REQUIRE(info != nullptr) << where << ": unknown camera model '" << cam.model << "'";
  SKYSWEEP_REQUIRE(info->id <= 1)
      << where << ": camera " << cam.id << " uses distortion model " << cam.model
      << "; only PINHOLE and SIMPLE_PINHOLE are supported (undistort the images first, e.g. "
         "colmap image_undistorter)";
  SKYSWEEP_REQUIRE(static_cast<int>(cam.params.size()) == info->num_params)
      << where << ": camera " << cam.id << " model " << cam.model << " needs " << info->num_params
      << " parameters, got " << cam.params.size();
  SKYSWEEP_REQUIRE(cam.width > 0 && cam.height > 0)
      << where << ": camera " << cam.id << " has non-positive size " << cam.width << "x"
      << cam.height;
  for (std::size_t i = 0; i < cam.params.size(); ++i) {
    SKYSWEEP_REQUIRE(std::isfinite(cam.params[i]))
        << where << ": camera " << cam.id << " parameter " << i << " is not finite";
  }
  const int num_focal = info->id == 0 ? 1 : 2;
  for (int i = 0; i < num_focal; ++i) {
    SKYSWEEP_REQUIRE(cam.params[i] > 0)
        << where << ": camera " << cam.id << " focal length " << cam.params[i]
        << " is not positive (K would be singular or mirrored)";
  }
}

void ValidateQuaternion(const Eigen::Vector4d& q, const std::string& where) {
  SKYSWEEP_REQUIRE(q.allFinite()) << where << ": quaternion is not finite";
  SKYSWEEP_REQUIRE(q.norm() > 1e-9) << where << ": quaternion is zero (not a rotation)";
}

// ---------------------------------------------------------------------------------------------
// Text parsing helpers.

std::vector<std::string> Tokenize(const std::string& line) {
  std::vector<std::string> tokens;
  std::istringstream in(line);
  std::string t;
  while (in >> t) tokens.push_back(t);
  return tokens;
}

// Offset of the n-th (0-based) white-space separated token of `line`.
std::size_t NthTokenOffset(const std::string& line, int n) {
  std::size_t pos = 0;
  for (int k = 0;; ++k) {
    pos = line.find_first_not_of(" \t", pos);
    if (pos == std::string::npos || k == n) return pos == std::string::npos ? line.size() : pos;
    pos = line.find_first_of(" \t", pos);
    if (pos == std::string::npos) return line.size();
  }
}

std::string Where(const std::string& path, int line) { return path + ":" + std::to_string(line); }

double ParseDouble(const std::string& token, const std::string& where, const char* field) {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(token.c_str(), &end);
  SKYSWEEP_REQUIRE(end != token.c_str() && *end == '\0')
      << where << ": " << field << " '" << token << "' is not a number";
  SKYSWEEP_REQUIRE(std::isfinite(v))
      << where << ": " << field << " '" << token << "' is not finite";
  return v;
}

long long ParseInt(const std::string& token, const std::string& where, const char* field) {
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(token.c_str(), &end, 10);
  SKYSWEEP_REQUIRE(end != token.c_str() && *end == '\0' && errno == 0)
      << where << ": " << field << " '" << token << "' is not an integer";
  return v;
}

int ParseId(const std::string& token, const std::string& where, const char* field) {
  const long long v = ParseInt(token, where, field);
  SKYSWEEP_REQUIRE(v >= 0 && v <= std::numeric_limits<int>::max())
      << where << ": " << field << " " << v << " is out of range";
  return static_cast<int>(v);
}

// Reads a text file into lines (without '\r').
std::vector<std::string> ReadLines(const std::string& path) {
  std::ifstream in(path);
  SKYSWEEP_REQUIRE(in.good()) << path << ": cannot open file";
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(line);
  }
  SKYSWEEP_REQUIRE(!in.bad()) << path << ": read error";
  return lines;
}

bool IsSkippable(const std::string& line) {
  const std::size_t p = line.find_first_not_of(" \t");
  return p == std::string::npos || line[p] == '#';
}

void ReadCamerasText(const std::string& path, SparseModel* model) {
  const std::vector<std::string> lines = ReadLines(path);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (IsSkippable(lines[i])) continue;
    const std::string where = Where(path, static_cast<int>(i + 1));
    const std::vector<std::string> t = Tokenize(lines[i]);
    SKYSWEEP_REQUIRE(t.size() >= 4)
        << where << ": expected 'CAMERA_ID MODEL WIDTH HEIGHT PARAMS...', got " << t.size()
        << " fields";
    ColmapCamera cam;
    cam.id = ParseId(t[0], where, "CAMERA_ID");
    cam.model = t[1];
    const long long w = ParseInt(t[2], where, "WIDTH");
    const long long h = ParseInt(t[3], where, "HEIGHT");
    SKYSWEEP_REQUIRE(w > 0 && h > 0 && w < (1 << 30) && h < (1 << 30))
        << where << ": camera size " << w << "x" << h << " is not valid";
    cam.width = static_cast<int>(w);
    cam.height = static_cast<int>(h);
    for (std::size_t k = 4; k < t.size(); ++k)
      cam.params.push_back(ParseDouble(t[k], where, "PARAM"));
    ValidateCamera(cam, where);
    SKYSWEEP_REQUIRE(model->cameras.emplace(cam.id, cam).second)
        << where << ": duplicate CAMERA_ID " << cam.id;
  }
}

void ReadImagesText(const std::string& path, SparseModel* model) {
  const std::vector<std::string> lines = ReadLines(path);
  std::size_t i = 0;
  while (i < lines.size()) {
    if (IsSkippable(lines[i])) {
      ++i;
      continue;
    }
    const std::string where = Where(path, static_cast<int>(i + 1));
    const std::vector<std::string> t = Tokenize(lines[i]);
    SKYSWEEP_REQUIRE(t.size() >= 10)
        << where << ": expected 'IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME', got " << t.size()
        << " fields";
    ColmapImage img;
    img.id = ParseId(t[0], where, "IMAGE_ID");
    const char* qnames[4] = {"QW", "QX", "QY", "QZ"};
    for (int k = 0; k < 4; ++k) img.qvec[k] = ParseDouble(t[1 + k], where, qnames[k]);
    const char* tnames[3] = {"TX", "TY", "TZ"};
    for (int k = 0; k < 3; ++k) img.tvec[k] = ParseDouble(t[5 + k], where, tnames[k]);
    img.camera_id = ParseId(t[8], where, "CAMERA_ID");
    // The name is the rest of the line (COLMAP allows no spaces, but be lenient at the end).
    img.name = lines[i].substr(NthTokenOffset(lines[i], 9));
    while (!img.name.empty() && (img.name.back() == ' ' || img.name.back() == '\t')) {
      img.name.pop_back();
    }
    ValidateQuaternion(img.qvec, where);
    SKYSWEEP_REQUIRE(model->cameras.count(img.camera_id) == 1)
        << where << ": image " << img.id << " refers to unknown CAMERA_ID " << img.camera_id;
    // The POINTS2D line follows immediately and may be empty (do not skip it).
    ++i;
    if (i < lines.size()) {
      const std::string where2 = Where(path, static_cast<int>(i + 1));
      const std::vector<std::string> p = Tokenize(lines[i]);
      SKYSWEEP_REQUIRE(p.size() % 3 == 0)
          << where2 << ": POINTS2D line of image " << img.id
          << " must hold (X Y POINT3D_ID) triples, got " << p.size() << " fields";
      img.points2d.reserve(p.size() / 3);
      for (std::size_t k = 0; k < p.size(); k += 3) {
        ColmapPoint2D pt;
        pt.xy.x() = ParseDouble(p[k], where2, "X");
        pt.xy.y() = ParseDouble(p[k + 1], where2, "Y");
        pt.point3d_id = ParseInt(p[k + 2], where2, "POINT3D_ID");
        SKYSWEEP_REQUIRE(pt.point3d_id >= -1)
            << where2 << ": POINT3D_ID " << pt.point3d_id << " is negative";
        img.points2d.push_back(pt);
      }
      ++i;
    }
    SKYSWEEP_REQUIRE(model->images.emplace(img.id, img).second)
        << where << ": duplicate IMAGE_ID " << img.id;
  }
}

void ReadPoints3DText(const std::string& path, SparseModel* model) {
  const std::vector<std::string> lines = ReadLines(path);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (IsSkippable(lines[i])) continue;
    const std::string where = Where(path, static_cast<int>(i + 1));
    const std::vector<std::string> t = Tokenize(lines[i]);
    SKYSWEEP_REQUIRE(t.size() >= 8 && (t.size() - 8) % 2 == 0)
        << where << ": expected 'POINT3D_ID X Y Z R G B ERROR (IMAGE_ID POINT2D_IDX)...', got "
        << t.size() << " fields";
    ColmapPoint3D pt;
    pt.id = ParseInt(t[0], where, "POINT3D_ID");
    SKYSWEEP_REQUIRE(pt.id >= 0) << where << ": POINT3D_ID " << pt.id << " is negative";
    const char* xyz[3] = {"X", "Y", "Z"};
    for (int k = 0; k < 3; ++k) pt.xyz[k] = ParseDouble(t[1 + k], where, xyz[k]);
    const char* rgb[3] = {"R", "G", "B"};
    for (int k = 0; k < 3; ++k) {
      const long long c = ParseInt(t[4 + k], where, rgb[k]);
      SKYSWEEP_REQUIRE(c >= 0 && c <= 255)
          << where << ": colour " << rgb[k] << " " << c << " is outside 0..255";
      pt.rgb[k] = static_cast<std::uint8_t>(c);
    }
    pt.error = ParseDouble(t[7], where, "ERROR");
    for (std::size_t k = 8; k < t.size(); k += 2) {
      pt.track.emplace_back(ParseId(t[k], where, "IMAGE_ID"),
                            ParseId(t[k + 1], where, "POINT2D_IDX"));
    }
    SKYSWEEP_REQUIRE(model->points3d.emplace(pt.id, pt).second)
        << where << ": duplicate POINT3D_ID " << pt.id;
  }
}

// ---------------------------------------------------------------------------------------------
// Binary parsing helpers (little-endian, as COLMAP writes on x86).

class BinaryReader {
 public:
  explicit BinaryReader(const std::string& path) : path_(path) {
    std::ifstream in(path, std::ios::binary);
    SKYSWEEP_REQUIRE(in.good()) << path << ": cannot open file";
    data_.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    SKYSWEEP_REQUIRE(!in.bad()) << path << ": read error";
  }
  template <typename T>
  T Read(const char* field) {
    SKYSWEEP_REQUIRE(pos_ + sizeof(T) <= data_.size())
        << path_ << ": byte offset " << pos_ << ": file ends inside " << field << " (truncated)";
    T v;
    std::memcpy(&v, data_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::string ReadCString(const char* field) {
    const std::size_t start = pos_;
    while (pos_ < data_.size() && data_[pos_] != '\0') ++pos_;
    SKYSWEEP_REQUIRE(pos_ < data_.size())
        << path_ << ": byte offset " << start << ": file ends inside " << field << " (truncated)";
    std::string s(data_.data() + start, pos_ - start);
    ++pos_;
    return s;
  }
  // Guards counts read from the file against absurd values before allocating.
  std::uint64_t ReadCount(const char* field, std::size_t min_bytes_each) {
    const std::size_t at = pos_;
    const auto n = Read<std::uint64_t>(field);
    SKYSWEEP_REQUIRE(min_bytes_each == 0 || n <= (data_.size() - pos_) / min_bytes_each)
        << path_ << ": byte offset " << at << ": " << field << " " << n
        << " exceeds what the file can hold (corrupt or truncated)";
    return n;
  }
  std::string Where() const { return path_ + ": byte offset " + std::to_string(pos_); }
  std::size_t pos() const { return pos_; }
  bool AtEnd() const { return pos_ == data_.size(); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::vector<char> data_;
  std::size_t pos_ = 0;
};

void ReadCamerasBinary(const std::string& path, SparseModel* model) {
  BinaryReader r(path);
  const std::uint64_t n = r.ReadCount("number of cameras", 24);
  for (std::uint64_t i = 0; i < n; ++i) {
    const std::string where = r.Where();
    ColmapCamera cam;
    const auto id = r.Read<std::uint32_t>("camera_id");
    SKYSWEEP_REQUIRE(id <= static_cast<std::uint32_t>(std::numeric_limits<int>::max()))
        << where << ": camera_id " << id << " is out of range";
    cam.id = static_cast<int>(id);
    const int model_id = r.Read<std::int32_t>("model_id");
    const CameraModelSpec* info = FindModel(model_id);
    SKYSWEEP_REQUIRE(info != nullptr) << where << ": unknown camera model id " << model_id;
    cam.model = info->name;
    const auto w = r.Read<std::uint64_t>("width");
    const auto h = r.Read<std::uint64_t>("height");
    SKYSWEEP_REQUIRE(w > 0 && h > 0 && w < (1u << 30) && h < (1u << 30))
        << where << ": camera size " << w << "x" << h << " is not valid";
    cam.width = static_cast<int>(w);
    cam.height = static_cast<int>(h);
    for (int k = 0; k < info->num_params; ++k) cam.params.push_back(r.Read<double>("params"));
    ValidateCamera(cam, where);
    SKYSWEEP_REQUIRE(model->cameras.emplace(cam.id, cam).second)
        << where << ": duplicate camera_id " << cam.id;
  }
  SKYSWEEP_REQUIRE(r.AtEnd()) << r.Where() << ": unexpected trailing bytes";
}

void ReadImagesBinary(const std::string& path, SparseModel* model) {
  BinaryReader r(path);
  const std::uint64_t n = r.ReadCount("number of images", 64);
  for (std::uint64_t i = 0; i < n; ++i) {
    const std::string where = r.Where();
    ColmapImage img;
    const auto id = r.Read<std::uint32_t>("image_id");
    SKYSWEEP_REQUIRE(id <= static_cast<std::uint32_t>(std::numeric_limits<int>::max()))
        << where << ": image_id " << id << " is out of range";
    img.id = static_cast<int>(id);
    for (int k = 0; k < 4; ++k) img.qvec[k] = r.Read<double>("qvec");
    for (int k = 0; k < 3; ++k) img.tvec[k] = r.Read<double>("tvec");
    const auto cam_id = r.Read<std::uint32_t>("camera_id");
    img.camera_id =
        static_cast<int>(std::min<std::uint32_t>(cam_id, std::numeric_limits<int>::max()));
    img.name = r.ReadCString("name");
    SKYSWEEP_REQUIRE(img.tvec.allFinite())
        << where << ": image " << img.id << " tvec is not finite";
    ValidateQuaternion(img.qvec, where);
    SKYSWEEP_REQUIRE(model->cameras.count(img.camera_id) == 1)
        << where << ": image " << img.id << " refers to unknown camera_id " << cam_id;
    const std::uint64_t np = r.ReadCount("number of points2D", 24);
    img.points2d.resize(np);
    for (std::uint64_t k = 0; k < np; ++k) {
      const std::string where2 = r.Where();
      img.points2d[k].xy.x() = r.Read<double>("point2D x");
      img.points2d[k].xy.y() = r.Read<double>("point2D y");
      SKYSWEEP_REQUIRE(img.points2d[k].xy.allFinite())
          << where2 << ": image " << img.id << " point2D " << k << " is not finite";
      const auto p3 = r.Read<std::uint64_t>("point3D_id");
      // COLMAP writes uint64 max (-1 as int64) for "no 3D point"; anything else above int64 max
      // would turn into a negative id.
      SKYSWEEP_REQUIRE(p3 == std::numeric_limits<std::uint64_t>::max() ||
                       p3 <= static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
          << where2 << ": image " << img.id << " point2D " << k << " point3D_id " << p3
          << " is out of range";
      img.points2d[k].point3d_id =
          p3 == std::numeric_limits<std::uint64_t>::max() ? -1 : static_cast<std::int64_t>(p3);
    }
    SKYSWEEP_REQUIRE(model->images.emplace(img.id, img).second)
        << where << ": duplicate image_id " << img.id;
  }
  SKYSWEEP_REQUIRE(r.AtEnd()) << r.Where() << ": unexpected trailing bytes";
}

void ReadPoints3DBinary(const std::string& path, SparseModel* model) {
  BinaryReader r(path);
  const std::uint64_t n = r.ReadCount("number of points3D", 43);
  for (std::uint64_t i = 0; i < n; ++i) {
    const std::string where = r.Where();
    ColmapPoint3D pt;
    const auto id = r.Read<std::uint64_t>("point3D_id");
    SKYSWEEP_REQUIRE(id <= static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
        << where << ": point3D_id is out of range";
    pt.id = static_cast<std::int64_t>(id);
    for (int k = 0; k < 3; ++k) pt.xyz[k] = r.Read<double>("xyz");
    for (int k = 0; k < 3; ++k) pt.rgb[k] = r.Read<std::uint8_t>("rgb");
    pt.error = r.Read<double>("error");
    SKYSWEEP_REQUIRE(pt.xyz.allFinite()) << where << ": point " << pt.id << " is not finite";
    SKYSWEEP_REQUIRE(std::isfinite(pt.error))
        << where << ": point " << pt.id << " error is not finite";
    const std::uint64_t len = r.ReadCount("track length", 8);
    pt.track.reserve(len);
    for (std::uint64_t k = 0; k < len; ++k) {
      const auto image_id = r.Read<std::uint32_t>("track image_id");
      const auto idx = r.Read<std::uint32_t>("track point2D_idx");
      constexpr auto kMaxId = static_cast<std::uint32_t>(std::numeric_limits<int>::max());
      SKYSWEEP_REQUIRE(image_id <= kMaxId && idx <= kMaxId)
          << where << ": point " << pt.id << " track element " << k << " (image_id " << image_id
          << ", point2D_idx " << idx << ") is out of range";
      pt.track.emplace_back(static_cast<int>(image_id), static_cast<int>(idx));
    }
    SKYSWEEP_REQUIRE(model->points3d.emplace(pt.id, pt).second)
        << where << ": duplicate point3D_id " << pt.id;
  }
  SKYSWEEP_REQUIRE(r.AtEnd()) << r.Where() << ": unexpected trailing bytes";
}

// ---------------------------------------------------------------------------------------------
// Writing.

// Writes several files so that either all are replaced or (on an error before the renames) none:
// every file goes to a temporary name first, then all are renamed.
void WriteFilesTogether(
    const std::vector<std::pair<fs::path, std::function<void(std::ostream&)>>>& files,
    bool binary) {
  std::vector<fs::path> temps;
  try {
    for (const auto& [path, write] : files) {
      fs::path name(".");
      name += path.filename();
      name += ".tmp";
      fs::path temp = path.parent_path() / name;
      temps.push_back(temp);
      std::ofstream out(temp, binary ? std::ios::binary | std::ios::trunc : std::ios::trunc);
      SKYSWEEP_REQUIRE(out.good()) << path.string() << ": cannot open for writing";
      write(out);
      out.flush();
      SKYSWEEP_REQUIRE(out.good()) << path.string() << ": write failed (disk full?)";
    }
    for (std::size_t i = 0; i < files.size(); ++i) {
      std::error_code ec;
      fs::rename(temps[i], files[i].first, ec);
      SKYSWEEP_REQUIRE(!ec) << files[i].first.string() << ": cannot rename into place ("
                            << ec.message() << ")";
    }
  } catch (...) {
    for (const fs::path& t : temps) {
      std::error_code ignore;
      fs::remove(t, ignore);
    }
    throw;
  }
}

// Runs `write(folder)` so that a folder `dir` that does not exist yet appears complete or not at
// all: the files go to a hidden sibling folder that is renamed to `dir` at the end. An existing
// `dir` is written in place (each file set replaced together by WriteFilesTogether).
void WriteModelFolder(const std::string& dir, const std::function<void(const fs::path&)>& write) {
  SKYSWEEP_REQUIRE(!dir.empty()) << "sparse model output folder name is empty";
  std::error_code ec;
  if (fs::is_directory(dir, ec)) {
    write(fs::path(dir));
    return;
  }
  SKYSWEEP_REQUIRE(!fs::exists(dir, ec)) << dir << ": exists and is not a folder";
  fs::path target = fs::path(dir);
  if (target.filename().empty()) target = target.parent_path();  // trailing slash
  const fs::path parent = target.has_parent_path() ? target.parent_path() : fs::path(".");
  EnsureDirectory(parent.string());
  fs::path temp_name(".");
  temp_name += target.filename();
  temp_name += ".partial";
  const fs::path temp = parent / temp_name;
  fs::remove_all(temp, ec);
  try {
    EnsureDirectory(temp.string());
    write(temp);
    fs::rename(temp, target, ec);
    SKYSWEEP_REQUIRE(!ec) << dir << ": cannot rename the finished model into place ("
                          << ec.message() << ")";
  } catch (...) {
    std::error_code ignore;
    fs::remove_all(temp, ignore);
    throw;
  }
}

template <typename T>
void Put(std::ostream& out, T v) {
  out.write(reinterpret_cast<const char*>(&v), sizeof(T));
}

void WriteSparseModelTextFiles(const SparseModel& model, const fs::path& d);
void WriteSparseModelBinaryFiles(const SparseModel& model, const fs::path& d);

}  // namespace

// ---------------------------------------------------------------------------------------------

Eigen::Matrix3d QuaternionToRotation(const Eigen::Vector4d& qvec) {
  const Eigen::Vector4d q = qvec.normalized();
  return Eigen::Quaterniond(q[0], q[1], q[2], q[3]).toRotationMatrix();
}

Eigen::Vector4d RotationToQuaternion(const Eigen::Matrix3d& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  Eigen::Vector4d v(q.w(), q.x(), q.y(), q.z());
  if (v[0] < 0) v = -v;  // canonical sign: w >= 0
  return v;
}

Camera SparseModel::CameraOf(int image_id) const {
  const auto it = images.find(image_id);
  SKYSWEEP_REQUIRE(it != images.end()) << "sparse model has no image with id " << image_id;
  const ColmapImage& img = it->second;
  const auto cit = cameras.find(img.camera_id);
  SKYSWEEP_REQUIRE(cit != cameras.end())
      << "image " << img.name << " refers to unknown camera id " << img.camera_id;
  const ColmapCamera& cam = cit->second;
  std::ostringstream where;
  where << "camera " << cam.id << " of image " << img.name;
  ValidateCamera(cam, where.str());
  double fx, fy, cx, cy;
  if (cam.model == "SIMPLE_PINHOLE") {
    fx = fy = cam.params[0];
    cx = cam.params[1];
    cy = cam.params[2];
  } else {
    fx = cam.params[0];
    fy = cam.params[1];
    cx = cam.params[2];
    cy = cam.params[3];
  }
  ValidateQuaternion(img.qvec, std::string("image ").append(img.name));
  SKYSWEEP_REQUIRE(img.tvec.allFinite()) << "image " << img.name << ": tvec is not finite";
  const Eigen::Matrix3d Rwc = QuaternionToRotation(img.qvec);  // world -> camera
  const Eigen::Matrix3d R = Rwc.transpose();
  const Eigen::Vector3d C = -R * img.tvec;
  try {
    return Camera::FromIntrinsics(fx, fy, cx, cy, cam.width, cam.height, R, C);
  } catch (const InputError& e) {
    SKYSWEEP_FAIL() << "image " << img.name << ": " << e.what();
  }
}

const ColmapImage* SparseModel::FindImage(const std::string& name) const {
  for (const auto& [id, img] : images) {
    if (img.name == name) return &img;
  }
  return nullptr;
}

std::vector<int> SparseModel::ImageIdsInNameOrder() const {
  std::vector<int> ids;
  ids.reserve(images.size());
  for (const auto& [id, img] : images) ids.push_back(id);
  std::stable_sort(ids.begin(), ids.end(),
                   [&](int a, int b) { return images.at(a).name < images.at(b).name; });
  return ids;
}

std::vector<double> SparseModel::ConsecutiveBaselines() const {
  const std::vector<int> ids = ImageIdsInNameOrder();
  std::vector<double> baselines;
  for (std::size_t i = 1; i < ids.size(); ++i) {
    baselines.push_back((CameraOf(ids[i]).C() - CameraOf(ids[i - 1]).C()).norm());
  }
  return baselines;
}

std::vector<std::string> SparseModel::ImageNamesInOrder() const {
  std::vector<std::string> names;
  for (int id : ImageIdsInNameOrder()) names.push_back(images.at(id).name);
  return names;
}

std::vector<Eigen::Vector3d> SparseModel::PointsSeenBy(int image_id) const {
  std::vector<Eigen::Vector3d> points;
  const auto it = images.find(image_id);
  if (it == images.end()) return points;
  for (const ColmapPoint2D& p : it->second.points2d) {
    if (p.point3d_id < 0) continue;
    const auto pit = points3d.find(p.point3d_id);
    if (pit != points3d.end()) points.push_back(pit->second.xyz);
  }
  return points;
}

int SparseModel::AddImage(const std::string& name, const Camera& camera) {
  SKYSWEEP_REQUIRE(!name.empty() && name.find_first_of(" \t\r\n") == std::string::npos)
      << "image name '" << name << "' is empty or contains white space";
  SKYSWEEP_REQUIRE(FindImage(name) == nullptr) << "image " << name << " is already in the model";
  ColmapCamera cam;
  cam.id = cameras.empty() ? 1 : cameras.rbegin()->first + 1;
  cam.model = "PINHOLE";
  cam.width = camera.width();
  cam.height = camera.height();
  cam.params = {camera.fx(), camera.fy(), camera.cx(), camera.cy()};
  cameras.emplace(cam.id, cam);
  ColmapImage img;
  img.id = images.empty() ? 1 : images.rbegin()->first + 1;
  img.name = name;
  img.camera_id = cam.id;
  img.qvec = RotationToQuaternion(camera.RotationWorldToCamera());
  // t from the quaternion's (exactly orthonormal) rotation, so the centre C = -R(q)^T t is kept
  // exactly even when the input R was orthonormal only to a few digits (Strecha files: ~1e-6).
  img.tvec = -QuaternionToRotation(img.qvec) * camera.C();
  images.emplace(img.id, img);
  return img.id;
}

SparseModel ReadSparseModelText(const std::string& dir) {
  const fs::path d(dir);
  SparseModel model;
  const fs::path cams = d / "cameras.txt", imgs = d / "images.txt", pts = d / "points3D.txt";
  std::error_code ec;
  SKYSWEEP_REQUIRE(fs::is_regular_file(cams, ec)) << cams.string() << ": file not found";
  SKYSWEEP_REQUIRE(fs::is_regular_file(imgs, ec)) << imgs.string() << ": file not found";
  ReadCamerasText(cams.string(), &model);
  ReadImagesText(imgs.string(), &model);
  if (fs::is_regular_file(pts, ec)) ReadPoints3DText(pts.string(), &model);
  return model;
}

SparseModel ReadSparseModelBinary(const std::string& dir) {
  const fs::path d(dir);
  SparseModel model;
  const fs::path cams = d / "cameras.bin", imgs = d / "images.bin", pts = d / "points3D.bin";
  std::error_code ec;
  SKYSWEEP_REQUIRE(fs::is_regular_file(cams, ec)) << cams.string() << ": file not found";
  SKYSWEEP_REQUIRE(fs::is_regular_file(imgs, ec)) << imgs.string() << ": file not found";
  ReadCamerasBinary(cams.string(), &model);
  ReadImagesBinary(imgs.string(), &model);
  if (fs::is_regular_file(pts, ec)) ReadPoints3DBinary(pts.string(), &model);
  return model;
}

SparseModel ReadSparseModel(const std::string& dir) {
  std::error_code ec;
  SKYSWEEP_REQUIRE(fs::is_directory(dir, ec)) << dir << ": sparse model folder not found";
  if (fs::is_regular_file(fs::path(dir) / "cameras.txt", ec)) return ReadSparseModelText(dir);
  if (fs::is_regular_file(fs::path(dir) / "cameras.bin", ec)) return ReadSparseModelBinary(dir);
  SKYSWEEP_FAIL() << dir
                  << ": no COLMAP model found (expected cameras.txt/images.txt or "
                     "cameras.bin/images.bin)";
}

void WriteSparseModelText(const SparseModel& model, const std::string& dir) {
  WriteModelFolder(dir, [&](const fs::path& d) { WriteSparseModelTextFiles(model, d); });
}

void WriteSparseModelBinary(const SparseModel& model, const std::string& dir) {
  WriteModelFolder(dir, [&](const fs::path& d) { WriteSparseModelBinaryFiles(model, d); });
}

namespace {
void WriteSparseModelTextFiles(const SparseModel& model, const fs::path& d) {
  auto setup = [](std::ostream& out) {
    out << std::setprecision(std::numeric_limits<double>::max_digits10);
  };
  auto cameras = [&](std::ostream& out) {
    setup(out);
    out << "# Camera list with one line of data per camera:\n"
           "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
        << "# Number of cameras: " << model.cameras.size() << "\n";
    for (const auto& [id, c] : model.cameras) {
      out << id << ' ' << c.model << ' ' << c.width << ' ' << c.height;
      for (double p : c.params) out << ' ' << p;
      out << '\n';
    }
  };
  auto images = [&](std::ostream& out) {
    setup(out);
    out << "# Image list with two lines of data per image:\n"
           "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
           "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
        << "# Number of images: " << model.images.size() << "\n";
    for (const auto& [id, im] : model.images) {
      out << id;
      for (int k = 0; k < 4; ++k) out << ' ' << im.qvec[k];
      for (int k = 0; k < 3; ++k) out << ' ' << im.tvec[k];
      out << ' ' << im.camera_id << ' ' << im.name << '\n';
      for (std::size_t k = 0; k < im.points2d.size(); ++k) {
        if (k > 0) out << ' ';
        out << im.points2d[k].xy.x() << ' ' << im.points2d[k].xy.y() << ' '
            << im.points2d[k].point3d_id;
      }
      out << '\n';
    }
  };
  auto points = [&](std::ostream& out) {
    setup(out);
    out << "# 3D point list with one line of data per point:\n"
           "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n"
        << "# Number of points: " << model.points3d.size() << "\n";
    for (const auto& [id, p] : model.points3d) {
      out << id << ' ' << p.xyz.x() << ' ' << p.xyz.y() << ' ' << p.xyz.z() << ' ' << int(p.rgb[0])
          << ' ' << int(p.rgb[1]) << ' ' << int(p.rgb[2]) << ' ' << p.error;
      for (const auto& [image_id, idx] : p.track) out << ' ' << image_id << ' ' << idx;
      out << '\n';
    }
  };
  WriteFilesTogether(
      {{d / "cameras.txt", cameras}, {d / "images.txt", images}, {d / "points3D.txt", points}},
      /*binary=*/false);
}

void WriteSparseModelBinaryFiles(const SparseModel& model, const fs::path& d) {
  auto cameras = [&](std::ostream& out) {
    Put<std::uint64_t>(out, model.cameras.size());
    for (const auto& [id, c] : model.cameras) {
      const CameraModelSpec* info = FindModel(c.model);
      SKYSWEEP_REQUIRE(info != nullptr) << "camera " << id << ": unknown model " << c.model;
      SKYSWEEP_REQUIRE(static_cast<int>(c.params.size()) == info->num_params)
          << "camera " << id << ": wrong parameter count for " << c.model;
      Put<std::uint32_t>(out, static_cast<std::uint32_t>(id));
      Put<std::int32_t>(out, info->id);
      Put<std::uint64_t>(out, static_cast<std::uint64_t>(c.width));
      Put<std::uint64_t>(out, static_cast<std::uint64_t>(c.height));
      for (double p : c.params) Put<double>(out, p);
    }
  };
  auto images = [&](std::ostream& out) {
    Put<std::uint64_t>(out, model.images.size());
    for (const auto& [id, im] : model.images) {
      Put<std::uint32_t>(out, static_cast<std::uint32_t>(id));
      for (int k = 0; k < 4; ++k) Put<double>(out, im.qvec[k]);
      for (int k = 0; k < 3; ++k) Put<double>(out, im.tvec[k]);
      Put<std::uint32_t>(out, static_cast<std::uint32_t>(im.camera_id));
      out.write(im.name.c_str(), static_cast<std::streamsize>(im.name.size() + 1));
      Put<std::uint64_t>(out, im.points2d.size());
      for (const ColmapPoint2D& p : im.points2d) {
        Put<double>(out, p.xy.x());
        Put<double>(out, p.xy.y());
        Put<std::uint64_t>(out, p.point3d_id < 0 ? std::numeric_limits<std::uint64_t>::max()
                                                 : static_cast<std::uint64_t>(p.point3d_id));
      }
    }
  };
  auto points = [&](std::ostream& out) {
    Put<std::uint64_t>(out, model.points3d.size());
    for (const auto& [id, p] : model.points3d) {
      Put<std::uint64_t>(out, static_cast<std::uint64_t>(id));
      for (int k = 0; k < 3; ++k) Put<double>(out, p.xyz[k]);
      for (int k = 0; k < 3; ++k) Put<std::uint8_t>(out, p.rgb[k]);
      Put<double>(out, p.error);
      Put<std::uint64_t>(out, p.track.size());
      for (const auto& [image_id, idx] : p.track) {
        Put<std::uint32_t>(out, static_cast<std::uint32_t>(image_id));
        Put<std::uint32_t>(out, static_cast<std::uint32_t>(idx));
      }
    }
  };
  WriteFilesTogether(
      {{d / "cameras.bin", cameras}, {d / "images.bin", images}, {d / "points3D.bin", points}},
      /*binary=*/true);
}

}  // namespace

}  // namespace skysweep
