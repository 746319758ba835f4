#include <filesystem>

#include "roi_source.h"
#include "skysweep/core/error.h"
#include "skysweep/io/roi_json.h"

namespace skysweep::pipeline {
namespace {

class FileRoiSource final : public RoiSource {
 public:
  FileRoiSource(std::string dir, float threshold) : dir_(std::move(dir)), threshold_(threshold) {}
  std::vector<Roi> Find(const std::string& image_name, ImageView<const std::uint8_t>,
                        int frame_width, int frame_height) override {
    const std::string path =
        (std::filesystem::path(dir_) / std::filesystem::path(image_name).stem()).string() + ".json";
    const RoiList list = ReadRoiJson(path);
    SKYSWEEP_REQUIRE(list.width == frame_width && list.height == frame_height)
        << path << ": RoIs are for a " << list.width << "x" << list.height << " image, but "
        << image_name << " is " << frame_width << "x" << frame_height;
    std::vector<Roi> rois;
    for (const Roi& r : list.rois) {
      if (r.score >= threshold_) rois.push_back(r);
    }
    return rois;
  }
  std::string Describe() const override { return "RoI files in " + dir_; }

 private:
  std::string dir_;
  float threshold_;
};

}  // namespace

std::unique_ptr<RoiSource> MakeFileRoiSource(const std::string& dir, float score_threshold) {
  SKYSWEEP_REQUIRE_FIELD(std::filesystem::is_directory(dir), "rois_dir")
      << dir << " is not a folder";
  return std::make_unique<FileRoiSource>(dir, score_threshold);
}

}  // namespace skysweep::pipeline
