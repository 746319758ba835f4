// Point-to-plane ICP of measured building points against the city model's triangles.
#include "skysweep/change/registration.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "skysweep/core/error.h"

namespace skysweep::change {

FieldError RegistrationOptions::Validate() const {
  if (iterations < 1 || iterations > 1000) {
    return InvalidField("iterations") << "= " << iterations << " must be in [1, 1000]";
  }
  if (!(huber_m > 0 && huber_m < 100)) {
    return InvalidField("huber_m") << "= " << huber_m << " must be in (0, 100)";
  }
  if (!(max_distance_m > 0 && max_distance_m < 1000)) {
    return InvalidField("max_distance_m") << "= " << max_distance_m << " must be in (0, 1000)";
  }
  return {};
}

std::vector<BuildingPoint> BuildingPointsOfKeyFrame(const CityModel& model, const ModelView& view,
                                                    const KeyFrameMeasurement& m, double margin_m,
                                                    int stride) {
  std::vector<BuildingPoint> out;
  const Camera& cam = view.camera;
  const int W = view.depth.width(), H = view.depth.height();
  SKYSWEEP_CHECK(m.depth.width == W && m.depth.height == H) << "depth and view sizes";
  stride = std::max(1, stride);
  for (const ModelView::Visible& v : view.visible) {
    const CityBuilding& b = model.buildings[v.building];
    // The visible box, a quarter wider on each side (a misregistered building is seen beside it).
    const int dx = (v.x1 - v.x0) / 4 + 2, dy = (v.y1 - v.y0) / 4 + 2;
    for (int y = std::max(0, v.y0 - dy); y < std::min(H, v.y1 + dy); y += stride) {
      for (int x = std::max(0, v.x0 - dx); x < std::min(W, v.x1 + dx); x += stride) {
        const double z = m.depth(x, y);
        if (!(z > 0)) continue;
        const Vector3d X = cam.BackProject(Eigen::Vector2d(x + 0.5, y + 0.5), z);
        const Eigen::Vector2d p = model.PlanOf(X);
        if (p.x() < b.min_x - margin_m || p.x() > b.max_x + margin_m ||
            p.y() < b.min_y - margin_m || p.y() > b.max_y + margin_m)
          continue;
        // Ground next to the walls would pull the walls' feet; it is not the building.
        if (model.HeightOf(X) - b.ground_z < 1.5) continue;
        out.push_back({v.building, X});
      }
    }
  }
  return out;
}

namespace {

// The point of triangle (a, b, c) closest to p (Voronoi regions of vertices, edges, face).
Vector3d ClosestPointOnTriangle(const Vector3d& p, const Vector3d& a, const Vector3d& b,
                                const Vector3d& c) {
  const Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0)
    return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

struct Match {
  Vector3d q, n;  // closest model point and its triangle's normal
  double distance = 1e300;
};

Match ClosestOnBuilding(const CityBuilding& b, const Vector3d& p) {
  Match best;
  for (const Eigen::Vector3i& t : b.triangles) {
    const Vector3d& A = b.vertices[t[0]];
    const Vector3d& B = b.vertices[t[1]];
    const Vector3d& C = b.vertices[t[2]];
    const Vector3d n = (B - A).cross(C - A);
    if (!(n.norm() > 1e-12)) continue;
    const Vector3d q = ClosestPointOnTriangle(p, A, B, C);
    const double d = (p - q).norm();
    if (d < best.distance) best = {q, n.normalized(), d};
  }
  return best;
}

// The model's transform after the points moved by (Rp, tp): the model moves by the inverse
// motion, X' = Rp^T (X - tp), re-orthonormalised (the composition of rotations drifts by
// rounding).
CityTransform MovedByInverse(const CityTransform& transform, const Matrix3d& Rp,
                             const Vector3d& tp) {
  CityTransform t = transform;
  t.rotation = Rp.transpose() * transform.rotation;
  t.translation = Rp.transpose() * (transform.translation - tp);
  const Eigen::JacobiSVD<Matrix3d> svd(t.rotation, Eigen::ComputeFullU | Eigen::ComputeFullV);
  t.rotation = svd.matrixU() * svd.matrixV().transpose();
  return t;
}

}  // namespace

RegistrationResult RefineRegistration(const CityModel& model,
                                      const std::vector<BuildingPoint>& points,
                                      const RegistrationOptions& options) {
  ThrowIfInvalid(options.Validate().Prefixed("registration"));
  // The motion (Rp, tp) that brings the measured points onto the model; the model then moves by
  // its inverse.
  Matrix3d Rp = Matrix3d::Identity();
  Vector3d tp = Vector3d::Zero();
  RegistrationResult result;
  // Rotations are about the points' centroid (about the model's origin, possibly kilometres
  // away, rotation and translation would be nearly the same unknown).
  Vector3d c = Vector3d::Zero();
  for (const BuildingPoint& bp : points) c += bp.point;
  if (!points.empty()) c /= static_cast<double>(points.size());
  // Normal equations of the Huber-weighted residuals at the current motion (A, g may be null),
  // the median |r| and the Huber cost of the used points.
  auto residuals = [&](const Matrix3d& R, const Vector3d& t, Eigen::Matrix<double, 6, 6>* A,
                       Eigen::Matrix<double, 6, 1>* g, double* median_abs, double* cost) {
    int used = 0;
    std::vector<double> abs_r;
    *cost = 0;
    const double h = options.huber_m;
    for (const BuildingPoint& bp : points) {
      const Vector3d p = R * bp.point + t;
      const Match match = ClosestOnBuilding(model.buildings[bp.building], p);
      if (match.distance > options.max_distance_m) continue;
      const double r = match.n.dot(p - match.q);
      ++used;
      abs_r.push_back(std::abs(r));
      *cost += std::abs(r) <= h ? 0.5 * r * r : h * (std::abs(r) - 0.5 * h);
      if (A == nullptr) continue;
      const double w = std::abs(r) <= h ? 1.0 : h / std::abs(r);
      Eigen::Matrix<double, 6, 1> J;
      J << (p - c).cross(match.n), match.n;  // d r / d (omega, tau), rotation about c
      *A += w * J * J.transpose();
      *g -= w * J * r;
    }
    std::nth_element(abs_r.begin(), abs_r.begin() + abs_r.size() / 2, abs_r.end());
    *median_abs = abs_r.empty() ? 0 : abs_r[abs_r.size() / 2];
    return used;
  };
  for (int it = 0; it < options.iterations; ++it) {
    Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    double median = 0, cost = 0;
    const int used = residuals(Rp, tp, &A, &g, &median, &cost);
    if (it == 0) result.median_before_m = median;
    SKYSWEEP_REQUIRE(used >= 50) << "registration refinement: " << used
                                 << " points near unchanged buildings; at least 50 needed";
    A.diagonal().array() += 1e-9 * A.trace();  // a flat scene leaves some directions free
    const Eigen::Matrix<double, 6, 1> x = A.ldlt().solve(g);
    const Vector3d omega = x.head<3>(), tau = x.tail<3>();
    const double angle = omega.norm();
    const Matrix3d Rinc = angle > 0 ? Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix()
                                    : Matrix3d::Identity();
    const Matrix3d R_next = Rinc * Rp;
    const Vector3d t_next = Rinc * (tp - c) + c + tau;
    // Keep a step only when it lowers the robust cost (re-associated points can make it worse).
    double next_median = 0, next_cost = 0;
    residuals(R_next, t_next, nullptr, nullptr, &next_median, &next_cost);
    if (!(next_cost < cost)) break;
    Rp = R_next;
    tp = t_next;
    if (angle < 1e-9 && tau.norm() < 1e-6) break;
  }
  double final_cost = 0;
  result.points = residuals(Rp, tp, nullptr, nullptr, &result.median_after_m, &final_cost);
  if (result.median_after_m > result.median_before_m) {  // not better where it counts: keep it
    Rp = Matrix3d::Identity();
    tp = Vector3d::Zero();
    result.points = residuals(Rp, tp, nullptr, nullptr, &result.median_after_m, &final_cost);
    result.refined = false;
  }
  const CityTransform t = MovedByInverse(model.transform, Rp, tp);
  result.transform = t;
  result.translation_change = t.translation - model.transform.translation;
  result.rotation_change_deg = Eigen::AngleAxisd(Rp).angle() * 180.0 / M_PI;
  return result;
}

CityModel WithTransform(const CityModel& model, const CityTransform& transform) {
  std::vector<CityBuilding> file_frame = model.buildings;
  for (CityBuilding& b : file_frame)
    for (Vector3d& v : b.vertices) v = model.transform.FromSequence(v);
  return MakeCityModel(std::move(file_frame), transform, model.source);
}

std::vector<bool> LooksUnchanged(const ChangeSummary& summary, double max_abs_dh) {
  std::vector<bool> out;
  for (const FusedBuilding& b : summary.buildings)
    out.push_back(b.label == ChangeLabel::kUnchanged ||
                  (b.label == ChangeLabel::kHeightChanged && std::abs(b.dh) < max_abs_dh));
  return out;
}

}  // namespace skysweep::change
