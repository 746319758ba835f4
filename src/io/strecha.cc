// Strecha et al. (CVPR 2008) ".camera" files and data sets -> skysweep cameras / COLMAP models.
// The file stores K, radial distortion (must be zero), R camera-to-world, C and the image size,
// i.e. P = K [R^T | -R^T C] (see MANIFEST of herzjesu-p8). Deviation: non-zero distortion is
// rejected.
#include "skysweep/io/strecha.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "skysweep/core/error.h"
#include "skysweep/core/logging.h"
#include "skysweep/io/image_io.h"

namespace skysweep {
namespace fs = std::filesystem;
namespace {

bool IsImageFile(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".tif" || ext == ".tiff" ||
         ext == ".bmp" || ext == ".ppm" || ext == ".pgm";
}

std::vector<fs::path> ListImages(const fs::path& dir) {
  std::vector<fs::path> images;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (entry.is_regular_file() && IsImageFile(entry.path())) images.push_back(entry.path());
  }
  std::sort(images.begin(), images.end(),
            [](const fs::path& a, const fs::path& b) { return a.filename() < b.filename(); });
  return images;
}

}  // namespace

Camera ReadStrechaCamera(const std::string& path) {
  std::error_code ec;
  SKYSWEEP_REQUIRE(fs::is_regular_file(path, ec)) << path << ": camera file not found";
  std::ifstream in(path);
  SKYSWEEP_REQUIRE(in.good()) << path << ": cannot open camera file";
  // Non-empty lines with their 1-based line numbers.
  std::vector<std::pair<int, std::vector<double>>> rows;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    std::istringstream ls(line);
    std::vector<double> values;
    std::string token;
    while (ls >> token) {
      char* end = nullptr;
      const double v = std::strtod(token.c_str(), &end);
      SKYSWEEP_REQUIRE(end != token.c_str() && *end == '\0')
          << path << ":" << line_no << ": '" << token << "' is not a number";
      SKYSWEEP_REQUIRE(std::isfinite(v))
          << path << ":" << line_no << ": value '" << token << "' is not finite";
      values.push_back(v);
    }
    if (!values.empty()) rows.emplace_back(line_no, std::move(values));
  }
  SKYSWEEP_REQUIRE(rows.size() == 9)
      << path << ": expected 9 lines (K 3 rows, distortion, R 3 rows, C, W H), found "
      << rows.size();
  const char* what[9] = {"K row 1", "K row 2", "K row 3",  "distortion k1 k2 k3", "R row 1",
                         "R row 2", "R row 3", "centre C", "image size W H"};
  for (int r = 0; r < 9; ++r) {
    const std::size_t expected = r == 8 ? 2 : 3;
    SKYSWEEP_REQUIRE(rows[r].second.size() == expected)
        << path << ":" << rows[r].first << ": " << what[r] << " needs " << expected
        << " numbers, found " << rows[r].second.size();
  }
  Matrix3d K, R;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      K(r, c) = rows[r].second[c];
      R(r, c) = rows[4 + r].second[c];
    }
  }
  const std::vector<double>& dist = rows[3].second;
  SKYSWEEP_REQUIRE(dist[0] == 0 && dist[1] == 0 && dist[2] == 0)
      << path << ":" << rows[3].first << ": radial distortion " << dist[0] << " " << dist[1] << " "
      << dist[2] << " is not zero (only undistorted images are supported)";
  const Vector3d C(rows[7].second[0], rows[7].second[1], rows[7].second[2]);
  const double w = rows[8].second[0], h = rows[8].second[1];
  SKYSWEEP_REQUIRE(w == std::floor(w) && h == std::floor(h) && w > 0 && h > 0 && w < 1e9 && h < 1e9)
      << path << ":" << rows[8].first << ": image size " << w << " " << h
      << " is not two positive integers";
  SKYSWEEP_REQUIRE(std::abs(K.determinant()) > 1e-12)
      << path << ": K (lines " << rows[0].first << "-" << rows[2].first << ") is singular";
  try {
    return Camera(K, R, C, static_cast<int>(w), static_cast<int>(h));
  } catch (const InputError& e) {
    SKYSWEEP_FAIL() << path << ": " << e.what();
  }
}

SparseModel ImportStrecha(const std::string& dir) {
  std::error_code ec;
  SKYSWEEP_REQUIRE(fs::is_directory(dir, ec)) << dir << ": data set folder not found";
  const fs::path root(dir);
  fs::path image_dir = root / "images";
  if (!fs::is_directory(image_dir, ec)) image_dir = root;
  const std::vector<fs::path> images = ListImages(image_dir);
  SKYSWEEP_REQUIRE(!images.empty())
      << image_dir.string() << ": no images (*.jpg, *.png, ...) found";

  SparseModel model;
  for (const fs::path& image : images) {
    const std::string name = image.filename().string();
    fs::path with_ext = image.filename(), stem_only = image.stem();
    with_ext += ".camera";
    stem_only += ".camera";
    const std::vector<fs::path> candidates = {
        root / "gt_dense_cameras" / with_ext, root / with_ext, image_dir / with_ext,
        root / "gt_dense_cameras" / stem_only, root / stem_only};
    const fs::path* found = nullptr;
    for (const fs::path& c : candidates) {
      if (fs::is_regular_file(c, ec)) {
        found = &c;
        break;
      }
    }
    SKYSWEEP_REQUIRE(found != nullptr)
        << image.string() << ": no camera file (expected " << candidates[0].string() << " or "
        << candidates[1].string() << ")";
    const Camera camera = ReadStrechaCamera(found->string());
    int w = 0, h = 0;
    ReadImageSize(image.string(), &w, &h);
    SKYSWEEP_REQUIRE(w == camera.width() && h == camera.height())
        << image.string() << ": image is " << w << "x" << h << " but " << found->string()
        << " says " << camera.width() << "x" << camera.height();
    model.AddImage(name, camera);
  }
  SKYSWEEP_LOG(kDebug) << "imported " << model.images.size() << " Strecha cameras from " << dir;
  return model;
}

}  // namespace skysweep
