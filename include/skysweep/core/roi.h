// Region of interest: an axis-aligned box in continuous pixel coordinates.
//
// Pixel i spans [i, i+1) (see camera.h): x0, y0 are inclusive, x1, y1 exclusive, so the box
// {0, 0, W, H} is the whole W x H image and its area in pixels is (x1 - x0) * (y1 - y0).
#pragma once

#include <array>
#include <string>
#include <utility>
#include <vector>

namespace skysweep {

// Integer pixel rectangle [x0, x1) x [y0, y1).
struct PixelRect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  int width() const { return x1 - x0; }
  int height() const { return y1 - y0; }
  long long area() const { return empty() ? 0 : static_cast<long long>(width()) * height(); }
  bool empty() const { return x1 <= x0 || y1 <= y0; }
  bool operator==(const PixelRect&) const = default;
};

// A simple closed polygon: vertices (x, y) in order, the last joined to the first.
using Polygon = std::vector<std::array<double, 2>>;

struct Roi {
  Roi() = default;
  Roi(double x0_, double y0_, double x1_, double y1_, float score_ = 1.0f,
      std::string label_ = "building")
      : x0(x0_), y0(y0_), x1(x1_), y1(y1_), score(score_), label(std::move(label_)) {}

  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  float score = 1.0f;
  std::string label = "building";
  // The object's outline (a building mask as polygons; pixels whose centre lies inside one of
  // them belong to it), in the same pixel coordinates as the box; empty = no mask known.
  std::vector<Polygon> outline;
  // The building's identity across the key-frames of a sequence (skysweep run); 0 = none.
  int building_id = 0;
  // The box was carried from earlier key-frames (their depth projected into this one), not found
  // by the detector here.
  bool carried = false;

  double width() const { return x1 - x0; }
  double height() const { return y1 - y0; }
  double area() const { return empty() ? 0.0 : width() * height(); }
  bool empty() const { return !(x1 > x0 && y1 > y0); }
  bool IsFinite() const;

  // Clipped to [0, width) x [0, height); may become empty (outline vertices are clamped too).
  Roi Clipped(int width, int height) const;
  // Coordinates multiplied by `factor` (an image resized by factor), the outline's too.
  Roi Scaled(double factor) const;
  // Box and outline with x multiplied by sx and y by sy.
  Roi Scaled(double sx, double sy) const;
  // The pixels the box touches (floor of the start, ceil of the end), clipped to the image.
  PixelRect CoveredPixels(int width, int height) const;
};

// Intersection box (empty() when the boxes do not overlap); score/label taken from `a`.
Roi Intersection(const Roi& a, const Roi& b);
// Smallest box enclosing both; score = max, label from `a`.
Roi Union(const Roi& a, const Roi& b);
// Intersection over union of the areas, 0 when either is empty.
double IoU(const Roi& a, const Roi& b);

// Throws InputError unless every box is finite, non-empty and lies within the W x H image
// (tolerance 1e-3 px). `what` names the source (a file name) in the message.
void ValidateRois(const std::vector<Roi>& rois, int width, int height, const std::string& what);

}  // namespace skysweep
