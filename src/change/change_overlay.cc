// change.png: the key-frame's labels over its reference image.
#include <opencv2/imgproc.hpp>

#include "skysweep/change/change.h"
#include "skysweep/core/error.h"
#include "skysweep/io/image_io.h"
#include "skysweep/io/roi_mask.h"

namespace skysweep::change {

namespace {

struct Rgb {
  std::uint8_t r, g, b;
};

Rgb LabelColour(const BuildingEvidence& e) {
  switch (e.label) {
    case ChangeLabel::kUnchanged:
      return {40, 200, 60};
    case ChangeLabel::kDemolished:
      return {230, 30, 30};
    case ChangeLabel::kHeightChanged:
      return e.dh > 0 ? Rgb{255, 150, 0} : Rgb{40, 110, 255};
    case ChangeLabel::kNew:
      return {230, 0, 230};
    case ChangeLabel::kUnobserved:
      break;
  }
  return {150, 150, 150};
}

void Blend(ImageU8* out, int x, int y, Rgb c, double alpha) {
  std::uint8_t* p = &(*out)(x, y, 0);
  p[0] = static_cast<std::uint8_t>((1 - alpha) * p[0] + alpha * c.r);
  p[1] = static_cast<std::uint8_t>((1 - alpha) * p[1] + alpha * c.g);
  p[2] = static_cast<std::uint8_t>((1 - alpha) * p[2] + alpha * c.b);
}

}  // namespace

ImageU8 DrawChangeOverlay(ImageView<const std::uint8_t> image, const ModelView& view,
                          const KeyFrameChange& change, const KeyFrameMeasurement& measurement) {
  const int W = view.depth.width(), H = view.depth.height();
  ImageU8 out = ResizeImageArea(image, W, H, /*rgb=*/true);
  std::vector<int> slot(1, -1);
  for (std::size_t i = 0; i < change.buildings.size(); ++i) {
    const int b = change.buildings[i].building;
    if (b >= static_cast<int>(slot.size())) slot.resize(b + 1, -1);
    slot[b] = static_cast<int>(i);
  }
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      const int b = view.BuildingAt(x, y);
      if (b < 0 || b >= static_cast<int>(slot.size()) || slot[b] < 0) continue;
      Blend(&out, x, y, LabelColour(change.buildings[slot[b]]), 0.45);
    }
  }
  // New buildings: their detector mask (or box) pixels off the model.
  std::vector<Roi> rois;
  for (const NewBuildingEvidence& c : change.new_buildings) rois.push_back(measurement.rois[c.roi]);
  const ImageU16 labels = RasterizeOutlines(rois, W, H);
  for (std::size_t k = 0; k < rois.size(); ++k) {
    const Roi box = rois[k].Clipped(W, H);
    for (int y = static_cast<int>(box.y0); y < static_cast<int>(std::ceil(box.y1)); ++y)
      for (int x = static_cast<int>(box.x0); x < static_cast<int>(std::ceil(box.x1)); ++x)
        if ((rois[k].outline.empty() || labels(x, y) == k + 1) && view.BuildingAt(x, y) < 0)
          Blend(&out, x, y, {230, 0, 230}, 0.55);
  }
  // Legend, top left.
  cv::Mat mat(H, W, CV_8UC3, out.data(), static_cast<std::size_t>(out.stride()));
  const std::pair<const char*, Rgb> legend[] = {
      {"unchanged", {40, 200, 60}}, {"demolished", {230, 30, 30}}, {"raised", {255, 150, 0}},
      {"lowered", {40, 110, 255}},  {"new", {230, 0, 230}},        {"unobserved", {150, 150, 150}}};
  const int row = std::max(12, H / 40);
  cv::rectangle(mat, cv::Rect(0, 0, 7 * row, row * 6 + row / 2), cv::Scalar(0, 0, 0), cv::FILLED);
  for (int i = 0; i < 6; ++i) {
    const Rgb c = legend[i].second;
    const int y = row / 4 + i * row;
    cv::rectangle(mat, cv::Rect(row / 4, y, row - row / 4, row - row / 4),
                  cv::Scalar(c.r, c.g, c.b), cv::FILLED);
    cv::putText(mat, legend[i].first, cv::Point(row + row / 4, y + row * 3 / 4),
                cv::FONT_HERSHEY_SIMPLEX, row / 30.0, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
  return out;
}

}  // namespace skysweep::change
