// Benchmark and evaluation data (bench/depth_benchmark.cc, eval/depth_accuracy.cc): Herz-Jesu of
// the shared data (herzjesu-p8, survey-grade cameras) as a 960x540 five-view bundle, reference
// 0003 with 0001, 0002, 0004 and 0005, each view centre-cropped to 16:9 and resized with its
// exact camera. Needs skysweep::io and the OpenCV bridge (src/io/opencv_image.h).
#pragma once

#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <string>

#include "depth_test_scene.h"
#include "opencv_image.h"
#include "skysweep/io/image_io.h"
#include "skysweep/io/strecha.h"

namespace skysweep::depth::testing {

inline std::string HerzJesuDir() { return std::string(SKYSWEEP_SHARED_DATA_DIR) + "/herzjesu-p8"; }

inline bool HerzJesuAvailable() {
  return std::filesystem::exists(HerzJesuDir() + "/images/0003.jpg");
}

// A view centre-cropped to 16:9 and resized to width x height, with its camera.
inline BundleView HerzJesuView(const SparseModel& model, const std::string& name, int width,
                               int height, ImageU8* image) {
  const ColmapImage* im = model.FindImage(name);
  BundleView v;
  v.name = name;
  const ImageU8 full = ReadImageRgb(HerzJesuDir() + "/images/" + name);
  const Camera cam = model.CameraOf(im->id);
  const int crop_h = full.width() * 9 / 16, y0 = (full.height() - crop_h) / 2;
  const cv::Mat roi = AsMat(full.view())(cv::Rect(0, y0, full.width(), crop_h));
  cv::Mat small;
  cv::resize(roi, small, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  *image = ImageFromMatU8(small);
  v.image = image->view();
  const Camera cropped = Camera::FromIntrinsics(cam.fx(), cam.fy(), cam.cx(), cam.cy() - y0,
                                                full.width(), crop_h, cam.R(), cam.C());
  v.camera = cropped.Resized(width, height);
  return v;
}

// The bundle (HerzJesuAvailable() must hold).
inline OwnedBundle HerzJesuBundle(int width = 960, int height = 540) {
  const SparseModel model = ImportStrecha(HerzJesuDir());
  OwnedBundle b;
  b.bundle.reference = HerzJesuView(model, "0003.jpg", width, height, &b.images[0]);
  const char* names[4] = {"0001.jpg", "0002.jpg", "0004.jpg", "0005.jpg"};
  for (int v = 0; v < 4; ++v)
    b.bundle.matching[v] = HerzJesuView(model, names[v], width, height, &b.images[v + 1]);
  return b;
}

}  // namespace skysweep::depth::testing
