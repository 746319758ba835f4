// The detector as a RoI source. Part of the LibTorch module (torch_module.h), not of the pipeline
// library: the pipeline reaches it through LoadTorchModule().
#include <algorithm>
#include <cmath>

#include "roi_source.h"
#include "skysweep/core/error.h"
#include "skysweep/detect/detector.h"

namespace skysweep::pipeline {

namespace {
class DetectorRoiSource final : public RoiSource {
 public:
  DetectorRoiSource(const std::string& path, float threshold, double scale, int threads)
      : path_(path), detector_(detect::Detector::Load(path)) {
    options_.score_threshold = threshold;
    options_.scale = scale;
    options_.num_threads = threads;
    ThrowIfInvalid(options_.Validate());
  }
  std::vector<Roi> Find(const std::string&, ImageView<const std::uint8_t> image, int frame_width,
                        int frame_height) override {
    if (image.width == frame_width && image.height == frame_height) {
      return detector_->Detect(image, options_);
    }
    std::vector<Roi> rois = detector_->Detect(image, OptionsFor(image.width, frame_width));
    for (Roi& r : rois) r = RoiResized(r, image.width, image.height, frame_width, frame_height);
    return rois;
  }
  void Prepare(int width, int height, int frame_width, int) override {
    detector_->WarmUp(width, height, OptionsFor(width, frame_width));
  }
  std::string Describe() const override { return "detector " + path_; }
  // The scale is relative to the stored frame; an image `width` px wide is the frame reduced.
  detect::DetectOptions OptionsFor(int width, int frame_width) const {
    detect::DetectOptions o = options_;
    if (o.scale > 0 && width != frame_width) o.scale *= static_cast<double>(frame_width) / width;
    return o;
  }
  int NeededLongSide(int stored_width, int stored_height) const override {
    const int long_side = std::max(stored_width, stored_height);
    if (options_.scale > 0) {
      return std::min(long_side, static_cast<int>(std::ceil(options_.scale * long_side)));
    }
    const int input = detector_->config().input_long_side;
    return input > 0 ? std::min(input, long_side) : long_side;
  }

 private:
  std::string path_;
  std::unique_ptr<detect::Detector> detector_;
  detect::DetectOptions options_;
};
}  // namespace

std::unique_ptr<RoiSource> MakeTorchDetectorRoiSource(const std::string& model_path,
                                                      float score_threshold, double scale,
                                                      int num_threads) {
  return std::make_unique<DetectorRoiSource>(model_path, score_threshold, scale, num_threads);
}

}  // namespace skysweep::pipeline
