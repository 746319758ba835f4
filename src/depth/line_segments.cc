// LSD line segment detector (line_segments.h). The arithmetic follows OpenCV's LSD_REFINE_STD
// path step by step (double precision, cv::fastAtan2 for every angle), so with the same seed
// order it finds the same segments.
#include "line_segments.h"

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace skysweep::depth {
namespace {

// OpenCV's defaults (createLineSegmentDetector()).
constexpr double kScale = 0.8;       // image down-sampling
constexpr double kSigmaScale = 0.6;  // Gaussian sigma = kSigmaScale / kScale
constexpr double kQuant = 2.0;       // gradient quantisation error bound
constexpr double kAngleTh = 22.5;    // angle tolerance, degrees
constexpr double kDensityTh = 0.7;   // minimal density of region points in the rectangle
constexpr int kBins = 1024;          // gradient bins of the seed order

constexpr double kNotDef = -1024.0;  // angle of a pixel without a level line
constexpr double kDegToRad = CV_PI / 180.0;
constexpr std::uint8_t kNotUsed = 0, kUsed = 1;

struct RegionPoint {
  int x, y;
  double angle, modgrad;
};

struct Rect {
  double x1, y1, x2, y2;  // end points of the centre line
  double width;
  double x, y;  // centre
  double theta, dx, dy;
};

double Dist(double x1, double y1, double x2, double y2) {
  return std::sqrt((x2 - x1) * (x2 - x1) + (y2 - y1) * (y2 - y1));
}
double DistSq(double x1, double y1, double x2, double y2) {
  return (x2 - x1) * (x2 - x1) + (y2 - y1) * (y2 - y1);
}
double AngleDiffSigned(double a, double b) {
  double d = a - b;
  while (d <= -CV_PI) d += 2 * CV_PI;
  while (d > CV_PI) d -= 2 * CV_PI;
  return d;
}

class Lsd {
 public:
  explicit Lsd(ImageView<const std::uint8_t> gray);
  std::vector<LineSegment> Detect(SeedOrder order);

 private:
  void LevelLineAngles();
  std::vector<int> Seeds(SeedOrder order) const;
  double RegionGrow(int x, int y, double prec);  // returns the region angle
  bool Aligned(int x, int y, double theta, double prec) const;
  bool RegionToRect(double reg_angle, double prec, Rect* rec) const;
  bool Refine(double reg_angle, double prec, Rect* rec);
  bool ReduceRegionRadius(double reg_angle, double prec, double density, Rect* rec);
  double Density(const Rect& rec) const {
    return static_cast<double>(reg_.size()) / (Dist(rec.x1, rec.y1, rec.x2, rec.y2) * rec.width);
  }
  std::size_t At(int x, int y) const { return static_cast<std::size_t>(y) * w_ + x; }

  cv::Mat scaled_;
  int w_ = 0, h_ = 0;
  double max_grad_ = -1;
  std::vector<double> angles_, modgrad_;
  std::vector<std::uint8_t> used_;
  std::vector<RegionPoint> reg_;
};

Lsd::Lsd(ImageView<const std::uint8_t> gray) {
  const cv::Mat image(gray.height, gray.width, CV_8UC1, const_cast<std::uint8_t*>(gray.data),
                      static_cast<std::size_t>(gray.stride));
  const double sigma = kSigmaScale / kScale;
  const int h = static_cast<int>(std::ceil(sigma * std::sqrt(2 * 3.0 * std::log(10.0))));
  cv::Mat blurred;
  cv::GaussianBlur(image, blurred, cv::Size(1 + 2 * h, 1 + 2 * h), sigma);
  cv::resize(blurred, scaled_, cv::Size(), kScale, kScale, cv::INTER_LINEAR_EXACT);
  w_ = scaled_.cols;
  h_ = scaled_.rows;
}

// Gradient norm and level-line angle per pixel (2x2 differences); the last row and column have
// none.
void Lsd::LevelLineAngles() {
  const double threshold = kQuant / std::sin(CV_PI * kAngleTh / 180.0);
  angles_.assign(static_cast<std::size_t>(w_) * h_, kNotDef);
  modgrad_.assign(angles_.size(), 0.0);
  for (int y = 0; y + 1 < h_; ++y) {
    const std::uint8_t* row = scaled_.ptr<std::uint8_t>(y);
    const std::uint8_t* next = scaled_.ptr<std::uint8_t>(y + 1);
    double* angle = angles_.data() + At(0, y);
    double* grad = modgrad_.data() + At(0, y);
    for (int x = 0; x + 1 < w_; ++x) {
      const int da = next[x + 1] - row[x];
      const int bc = row[x + 1] - next[x];
      const int gx = da + bc, gy = da - bc;
      const double norm = std::sqrt((gx * gx + gy * gy) / 4.0);
      grad[x] = norm;
      if (norm > threshold) {
        angle[x] = cv::fastAtan2(static_cast<float>(gx), static_cast<float>(-gy)) * kDegToRad;
        max_grad_ = std::max(max_grad_, norm);
      }
    }
  }
}

// The pixels with an angle, strongest gradient bin first.
std::vector<int> Lsd::Seeds(SeedOrder order) const {
  const double bin_coef = max_grad_ > 0 ? (kBins - 1) / max_grad_ : 0.0;
  const auto bin = [&](std::size_t i) { return static_cast<int>(modgrad_[i] * bin_coef); };
  std::vector<int> seeds;
  if (order == SeedOrder::kOpenCv) {
    // OpenCV's sequence: every pixel but the last row and column, raster order, std::sort.
    struct Entry {
      int index, bin;
    };
    std::vector<Entry> all;
    all.reserve(static_cast<std::size_t>(w_ - 1) * (h_ - 1));
    for (int y = 0; y + 1 < h_; ++y)
      for (int x = 0; x + 1 < w_; ++x) all.push_back({static_cast<int>(At(x, y)), bin(At(x, y))});
    std::sort(all.begin(), all.end(), [](const Entry& a, const Entry& b) { return a.bin > b.bin; });
    for (const Entry& e : all)
      if (angles_[e.index] != kNotDef) seeds.push_back(e.index);
    return seeds;
  }
  // Counting sort, descending bins, raster order within a bin.
  std::vector<int> count(kBins + 1, 0);
  for (std::size_t i = 0; i < angles_.size(); ++i)
    if (angles_[i] != kNotDef) ++count[kBins - 1 - std::min(bin(i), kBins - 1) + 1];
  for (int b = 0; b < kBins; ++b) count[b + 1] += count[b];
  seeds.resize(count[kBins]);
  for (std::size_t i = 0; i < angles_.size(); ++i)
    if (angles_[i] != kNotDef)
      seeds[count[kBins - 1 - std::min(bin(i), kBins - 1)]++] = static_cast<int>(i);
  return seeds;
}

bool Lsd::Aligned(int x, int y, double theta, double prec) const {
  const double a = angles_[At(x, y)];
  if (a == kNotDef) return false;
  double d = std::fabs(theta - a);
  if (d > 1.5 * CV_PI) d = std::fabs(d - 2 * CV_PI);
  return d <= prec;
}

// 8-connected pixels whose angle is within `prec` of the region's running mean angle, grown from
// (x, y) into reg_ (marked used).
double Lsd::RegionGrow(int x, int y, double prec) {
  reg_.clear();
  double reg_angle = angles_[At(x, y)];
  reg_.push_back({x, y, reg_angle, modgrad_[At(x, y)]});
  used_[At(x, y)] = kUsed;
  float sumdx = static_cast<float>(std::cos(reg_angle));
  float sumdy = static_cast<float>(std::sin(reg_angle));
  for (std::size_t i = 0; i < reg_.size(); ++i) {
    const int px = reg_[i].x, py = reg_[i].y;
    const int x0 = std::max(px - 1, 0), x1 = std::min(px + 1, w_ - 1);
    const int y0 = std::max(py - 1, 0), y1 = std::min(py + 1, h_ - 1);
    for (int yy = y0; yy <= y1; ++yy) {
      for (int xx = x0; xx <= x1; ++xx) {
        const std::size_t j = At(xx, yy);
        if (used_[j] == kUsed || !Aligned(xx, yy, reg_angle, prec)) continue;
        used_[j] = kUsed;
        const double angle = angles_[j];
        reg_.push_back({xx, yy, angle, modgrad_[j]});
        sumdx += std::cos(static_cast<float>(angle));
        sumdy += std::sin(static_cast<float>(angle));
        reg_angle = cv::fastAtan2(sumdy, sumdx) * kDegToRad;
      }
    }
  }
  return reg_angle;
}

// The rectangle of reg_: centre of mass (gradient-weighted), the principal axis of inertia as its
// direction (flipped to agree with reg_angle), the extents along and across it.
bool Lsd::RegionToRect(double reg_angle, double prec, Rect* rec) const {
  double x = 0, y = 0, sum = 0;
  for (const RegionPoint& p : reg_) {
    x += p.x * p.modgrad;
    y += p.y * p.modgrad;
    sum += p.modgrad;
  }
  if (!(sum > 0)) return false;
  x /= sum;
  y /= sum;
  double ixx = 0, iyy = 0, ixy = 0;
  for (const RegionPoint& p : reg_) {
    const double dx = p.x - x, dy = p.y - y;
    ixx += dy * dy * p.modgrad;
    iyy += dx * dx * p.modgrad;
    ixy -= dx * dy * p.modgrad;
  }
  if (ixx == 0 && iyy == 0 && ixy == 0) return false;
  const double lambda = 0.5 * (ixx + iyy - std::sqrt((ixx - iyy) * (ixx - iyy) + 4.0 * ixy * ixy));
  double theta = std::fabs(ixx) > std::fabs(iyy)
                     ? cv::fastAtan2(static_cast<float>(lambda - ixx), static_cast<float>(ixy))
                     : cv::fastAtan2(static_cast<float>(ixy), static_cast<float>(lambda - iyy));
  theta *= kDegToRad;
  if (std::fabs(AngleDiffSigned(theta, reg_angle)) > prec) theta += CV_PI;
  const double dx = std::cos(theta), dy = std::sin(theta);
  double l_min = 0, l_max = 0, w_min = 0, w_max = 0;
  for (const RegionPoint& p : reg_) {
    const double rx = p.x - x, ry = p.y - y;
    const double l = rx * dx + ry * dy;
    const double w = -rx * dy + ry * dx;
    if (l > l_max) {
      l_max = l;
    } else if (l < l_min) {
      l_min = l;
    }
    if (w > w_max) {
      w_max = w;
    } else if (w < w_min) {
      w_min = w;
    }
  }
  *rec = Rect{x + l_min * dx,
              y + l_min * dy,
              x + l_max * dx,
              y + l_max * dy,
              std::max(1.0, w_max - w_min),
              x,
              y,
              theta,
              dx,
              dy};
  return true;
}

// Density refinement: regrow with the angle tolerance estimated near the seed, then shrink the
// region's radius until enough of the rectangle is region.
bool Lsd::Refine(double reg_angle, double prec, Rect* rec) {
  if (Density(*rec) >= kDensityTh) return true;
  const double xc = reg_[0].x, yc = reg_[0].y, ang_c = reg_[0].angle;
  double sum = 0, s_sum = 0;
  int n = 0;
  for (const RegionPoint& p : reg_) {
    used_[At(p.x, p.y)] = kNotUsed;
    if (Dist(xc, yc, p.x, p.y) < rec->width) {
      const double d = AngleDiffSigned(p.angle, ang_c);
      sum += d;
      s_sum += d * d;
      ++n;
    }
  }
  const double mean = sum / n;
  const double tau = 2.0 * std::sqrt((s_sum - 2.0 * mean * sum) / n + mean * mean);
  reg_angle = RegionGrow(reg_[0].x, reg_[0].y, tau);
  if (reg_.size() < 2 || !RegionToRect(reg_angle, prec, rec)) return false;
  const double density = Density(*rec);
  return density >= kDensityTh || ReduceRegionRadius(reg_angle, prec, density, rec);
}

bool Lsd::ReduceRegionRadius(double reg_angle, double prec, double density, Rect* rec) {
  const double xc = reg_[0].x, yc = reg_[0].y;
  double rad_sq = std::max(DistSq(xc, yc, rec->x1, rec->y1), DistSq(xc, yc, rec->x2, rec->y2));
  while (density < kDensityTh) {
    rad_sq *= 0.75 * 0.75;
    for (std::size_t i = 0; i < reg_.size(); ++i) {
      if (DistSq(xc, yc, reg_[i].x, reg_[i].y) <= rad_sq) continue;
      used_[At(reg_[i].x, reg_[i].y)] = kNotUsed;
      std::swap(reg_[i], reg_.back());
      reg_.pop_back();
      --i;
    }
    if (reg_.size() < 2 || !RegionToRect(reg_angle, prec, rec)) return false;
    density = Density(*rec);
  }
  return true;
}

std::vector<LineSegment> Lsd::Detect(SeedOrder order) {
  std::vector<LineSegment> lines;
  if (w_ < 2 || h_ < 2) return lines;
  LevelLineAngles();
  const double prec = CV_PI * kAngleTh / 180.0, p = kAngleTh / 180.0;
  const double log_nt =
      5 * (std::log10(double(w_)) + std::log10(double(h_))) / 2 + std::log10(11.0);
  const std::size_t min_reg_size = static_cast<std::size_t>(-log_nt / std::log10(p));
  used_.assign(angles_.size(), kNotUsed);
  for (const int seed : Seeds(order)) {
    if (used_[seed] != kNotUsed) continue;
    const double reg_angle = RegionGrow(seed % w_, seed / w_, prec);
    if (reg_.size() < min_reg_size) continue;
    Rect rec;
    if (!RegionToRect(reg_angle, prec, &rec) || !Refine(reg_angle, prec, &rec)) continue;
    // Pixel-index frame of the input: +0.5 to pixel centres of the scaled image, then / scale.
    lines.push_back(
        {static_cast<float>((rec.x1 + 0.5) / kScale), static_cast<float>((rec.y1 + 0.5) / kScale),
         static_cast<float>((rec.x2 + 0.5) / kScale), static_cast<float>((rec.y2 + 0.5) / kScale)});
  }
  return lines;
}

}  // namespace

std::vector<LineSegment> DetectLineSegments(ImageView<const std::uint8_t> gray, SeedOrder order) {
  Lsd lsd(gray);
  return lsd.Detect(order);
}

}  // namespace skysweep::depth
