// Summary and consistency check of a COLMAP sparse model against its image files.
#include "skysweep/io/model_info.h"

#include <filesystem>
#include <iomanip>
#include <set>
#include <sstream>

#include "skysweep/core/error.h"
#include "skysweep/io/image_io.h"

namespace skysweep {
namespace fs = std::filesystem;

FieldError ModelInfoOptions::Validate() const {
  if (sparse_dir.empty()) return {"sparse_dir", "is required (the sparse model folder)"};
  return {};
}

ModelInfo InspectSparseModel(const ModelInfoOptions& options) {
  ThrowIfInvalid(options.Validate());
  std::error_code ec;
  if (!options.images_dir.empty()) {
    SKYSWEEP_REQUIRE(fs::is_directory(options.images_dir, ec))
        << options.images_dir << ": image folder not found";
  }
  ModelInfo info;
  info.sparse_dir = options.sparse_dir;
  const SparseModel model = ReadSparseModel(options.sparse_dir);
  info.format =
      fs::is_regular_file(fs::path(options.sparse_dir) / "cameras.txt", ec) ? "text" : "binary";
  for (const auto& [id, cam] : model.cameras) info.cameras.push_back(cam);
  info.num_points3d = model.points3d.size();

  std::set<std::string> seen;
  bool have_previous = false;
  Eigen::Vector3d previous = Eigen::Vector3d::Zero();
  for (int id : model.ImageIdsInNameOrder()) {
    const ColmapImage& img = model.images.at(id);
    ModelImageInfo im;
    im.id = id;
    im.name = img.name;
    im.camera_id = img.camera_id;
    im.num_points2d = static_cast<int>(img.points2d.size());
    const ColmapCamera& cam = model.cameras.at(img.camera_id);
    im.camera_width = cam.width;
    im.camera_height = cam.height;
    if (!seen.insert(img.name).second) {
      info.inconsistencies.push_back("image " + img.name + ": name appears more than once");
    }
    try {
      const Camera camera = model.CameraOf(id);
      im.centre = camera.C();
      if (have_previous) im.baseline_to_previous = (im.centre - previous).norm();
      previous = im.centre;
      have_previous = true;
    } catch (const InputError& e) {
      info.inconsistencies.push_back(std::string("invalid camera: ") + e.what());
    }
    if (!options.images_dir.empty()) {
      im.file_checked = true;
      const fs::path file = fs::path(options.images_dir) / img.name;
      if (!fs::is_regular_file(file, ec)) {
        info.inconsistencies.push_back("image " + img.name + ": file " + file.string() +
                                       " not found");
      } else {
        im.file_found = true;
        try {
          ReadImageSize(file.string(), &im.file_width, &im.file_height);
          if (im.file_width != cam.width || im.file_height != cam.height) {
            std::ostringstream msg;
            msg << "image " << img.name << ": file is " << im.file_width << "x" << im.file_height
                << " but camera " << cam.id << " says " << cam.width << "x" << cam.height;
            info.inconsistencies.push_back(msg.str());
          }
        } catch (const InputError& e) {
          info.inconsistencies.push_back("image " + img.name + ": " + e.what());
        }
      }
    }
    info.images.push_back(im);
  }
  return info;
}

std::string FormatModelInfo(const ModelInfo& info) {
  std::ostringstream out;
  out << "sparse model: " << info.sparse_dir << " (" << info.format << ")\n";
  out << "cameras: " << info.cameras.size() << "\n";
  for (const ColmapCamera& c : info.cameras) {
    out << "  camera " << c.id << ": " << c.model << " " << c.width << "x" << c.height << " params";
    for (double p : c.params) out << " " << std::setprecision(8) << p;
    out << "\n";
  }
  out << "images: " << info.images.size() << "\n";
  out << "points3D: " << info.num_points3d << "\n";
  out << "sequence order (by name):\n";
  out << std::fixed;
  for (std::size_t i = 0; i < info.images.size(); ++i) {
    const ModelImageInfo& im = info.images[i];
    out << "  " << std::setw(3) << i << "  " << im.name << "  id " << im.id << "  camera "
        << im.camera_id << "  C = (" << std::setprecision(3) << im.centre.x() << ", "
        << im.centre.y() << ", " << im.centre.z() << ")";
    if (i > 0) out << "  baseline " << std::setprecision(3) << im.baseline_to_previous << " m";
    if (im.file_checked) {
      if (im.file_found && im.file_width > 0) {
        out << "  file " << im.file_width << "x" << im.file_height;
      } else {
        out << "  file " << (im.file_found ? "unreadable" : "missing");
      }
    }
    out << "\n";
  }
  if (!info.images.empty() && info.images.front().file_checked) {
    std::set<std::pair<int, int>> sizes;
    for (const ModelImageInfo& im : info.images) {
      if (im.file_width > 0) sizes.insert({im.file_width, im.file_height});
    }
    out << "image sizes found:";
    if (sizes.empty()) out << " none";
    for (const auto& [w, h] : sizes) out << " " << w << "x" << h;
    out << "\n";
  }
  if (info.inconsistencies.empty()) {
    out << "inconsistencies: none\n";
  } else {
    out << "inconsistencies: " << info.inconsistencies.size() << "\n";
    for (const std::string& s : info.inconsistencies) out << "  warning: " << s << "\n";
  }
  return out.str();
}

}  // namespace skysweep
