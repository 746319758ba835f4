#include "camera_catalog.h"

#ifdef __GLIBC__
#include <malloc.h>
#endif

#include <unordered_map>

#include "frame_input.h"

namespace skysweep::pipeline {

void CameraCatalog::Load() {
  ExtractEntries(ReadSparseModel(dir_));
#ifdef __GLIBC__
  // The model's many small blocks are free now; hand them back to the system before the depth
  // engine allocates its volumes (glibc keeps freed heap memory resident otherwise).
  ::malloc_trim(0);
#endif
}

void CameraCatalog::ExtractEntries(const SparseModel& model) {
  names_in_order_ = model.ImageNamesInOrder();
  entries_.clear();
  // Each 3D point once, and per image the indices of the points it sees: a camera-resolution
  // model has tens of observations per point (4 bytes each here instead of a copied point).
  points_.clear();
  points_seen_.clear();
  std::unordered_map<std::int64_t, std::uint32_t> index_of;
  index_of.reserve(model.points3d.size());
  for (const auto& [id, point] : model.points3d) {
    index_of.emplace(id, static_cast<std::uint32_t>(points_.size()));
    points_.push_back(point.xyz);
  }
  for (const auto& [id, image] : model.images) {
    std::vector<std::uint32_t>& seen = points_seen_[image.name];
    for (const ColmapPoint2D& p : image.points2d) {
      if (p.point3d_id < 0) continue;
      const auto it = index_of.find(p.point3d_id);
      if (it != index_of.end()) seen.push_back(it->second);
    }
    seen.shrink_to_fit();
    Entry e;
    e.image_id = id;
    e.camera = model.CameraOf(id);
    try {
      e.depth_range = DepthRangeOfImage(model, dir_, id, image.name, e.camera);
    } catch (const InputError& error) {
      e.depth_range_error = {std::string(error.field()), std::string(error.detail())};
    }
    entries_.emplace(image.name, std::move(e));
  }
}

}  // namespace skysweep::pipeline
