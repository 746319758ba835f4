// The cameras of a run's sparse model by image name, with each image's depth range and the
// points it sees; reloaded when a frame's camera is missing (online runs whose model grows).
// Thread-safe.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "skysweep/core/camera.h"
#include "skysweep/core/error.h"
#include "skysweep/core/roi.h"
#include "skysweep/depth/depth_engine.h"
#include "skysweep/io/sparse_model.h"

namespace skysweep::pipeline {

class CameraCatalog {
 public:
  struct Entry {
    int image_id = 0;
    Camera camera;
    std::optional<depth::DepthRange> depth_range;  // from the points the image sees
    FieldError depth_range_error;                  // why there is none
  };
  explicit CameraCatalog(std::string dir) : dir_(std::move(dir)) { Load(); }
  std::vector<std::string> ImageNamesInOrder() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return names_in_order_;
  }
  // nullopt when the model has no such image (after one reload).
  std::optional<Entry> Find(const std::string& name) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = entries_.find(name);
    if (it == entries_.end()) {
      Load();
      it = entries_.find(name);
    }
    if (it == entries_.end()) return std::nullopt;
    return it->second;
  }
  // Throws InputError naming the model and the image when the image sees too few points.
  depth::DepthRange DepthRangeOf(const std::string& name) const {
    std::lock_guard<std::mutex> lock(mutex_);
    const Entry& e = entries_.at(name);
    if (!e.depth_range.has_value()) ThrowIfInvalid(e.depth_range_error);
    SKYSWEEP_CHECK(e.depth_range.has_value()) << "no depth range and no error for " << name;
    return *e.depth_range;
  }
  // Per-RoI depth ranges (depth::RoiDepthRangesFromPoints) from the points the image sees;
  // `camera` and `rois` in the same pixels.
  std::vector<depth::DepthRange> RoiRangesOf(const std::string& name, const Camera& camera,
                                             const std::vector<Roi>& rois) const {
    std::vector<Eigen::Vector3d> points;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      const std::vector<std::uint32_t>& seen = points_seen_.at(name);
      points.reserve(seen.size());
      for (const std::uint32_t i : seen) points.push_back(points_[i]);
    }
    return depth::RoiDepthRangesFromPoints(camera, rois, points);
  }

 private:
  void Load();
  void ExtractEntries(const SparseModel& model);

  std::string dir_;
  mutable std::mutex mutex_;
  std::vector<std::string> names_in_order_;
  std::map<std::string, Entry> entries_;
  std::vector<Eigen::Vector3d> points_;                            // the model's 3D points
  std::map<std::string, std::vector<std::uint32_t>> points_seen_;  // indices into points_
};

}  // namespace skysweep::pipeline
