// The city model rendered into a key-frame (z-depth, building index, roof-ness) with the synthetic
// renderer's scan converter, and the model-guided RoIs derived from it.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "lifted_box.h"
#include "skysweep/change/change.h"
#include "skysweep/core/error.h"
#include "skysweep/core/parallel.h"
#include "skysweep/synth/rasterizer.h"

namespace skysweep::change {

namespace {

using synth::internal::RasterizeTriangle;
using synth::internal::ScreenTriangle;
using synth::internal::SetRowRange;

constexpr double kNear = 0.5;  // near clipping plane, metres

struct Face {
  int building = 0;
  Vector3d normal;  // unit, sequence frame
  double d = 0;     // plane: normal . X + d = 0
};

// Whether any part of the box [lo, hi] may be seen by `camera` (conservative: the box is in
// front of the near plane and overlaps the image when its corners' projections are boxed).
bool InFrustum(const Camera& camera, const Vector3d& lo, const Vector3d& hi) {
  double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300;
  int in_front = 0;
  for (int c = 0; c < 8; ++c) {
    const Vector3d X((c & 1) ? hi.x() : lo.x(), (c & 2) ? hi.y() : lo.y(),
                     (c & 4) ? hi.z() : lo.z());
    const Vector3d p = camera.WorldToCamera(X);
    if (p.z() < kNear) continue;
    ++in_front;
    const double u = camera.fx() * p.x() / p.z() + camera.cx();
    const double v = camera.fy() * p.y() / p.z() + camera.cy();
    xmin = std::min(xmin, u);
    xmax = std::max(xmax, u);
    ymin = std::min(ymin, v);
    ymax = std::max(ymax, v);
  }
  if (in_front == 0) return false;
  if (in_front < 8) return true;  // straddles the near plane: keep (clipped when rasterised)
  return xmax >= 0 && ymax >= 0 && xmin <= camera.width() && ymin <= camera.height();
}

// Appends the screen triangles of one world triangle (clipped at z >= kNear), key = 1/z.
void ProjectTriangle(const Camera& camera, const Vector3d (&world)[3], int id,
                     std::vector<ScreenTriangle>* out) {
  Vector3d p[3];
  for (int v = 0; v < 3; ++v) p[v] = camera.WorldToCamera(world[v]);
  Vector3d poly[4];
  const int m = synth::internal::ClipToNearPlane(p, kNear, poly);
  double sx[4], sy[4], key[4];
  for (int v = 0; v < m; ++v) {
    key[v] = 1.0 / poly[v].z();
    sx[v] = camera.fx() * poly[v].x() * key[v] + camera.cx();
    sy[v] = camera.fy() * poly[v].y() * key[v] + camera.cy();
  }
  for (int v = 1; v + 1 < m; ++v) {
    ScreenTriangle st;
    const int idx[3] = {0, v, v + 1};
    for (int q = 0; q < 3; ++q) {
      st.x[q] = sx[idx[q]];
      st.y[q] = sy[idx[q]];
      st.key[q] = key[idx[q]];
    }
    st.id = id;
    SetRowRange(&st, camera.height());
    if (st.row0 < st.row1) out->push_back(st);
  }
}

// The faces of the buildings in the camera's frustum and their screen triangles (each one's id
// its face's index); returns the number of those buildings.
int ProjectModel(const CityModel& model, const Camera& camera, std::vector<Face>* faces,
                 std::vector<ScreenTriangle>* tris) {
  int num_culled_in = 0;
  for (std::size_t b = 0; b < model.buildings.size(); ++b) {
    const CityBuilding& building = model.buildings[b];
    if (!InFrustum(camera, building.bounds_min, building.bounds_max)) continue;
    ++num_culled_in;
    for (const Eigen::Vector3i& t : building.triangles) {
      const Vector3d world[3] = {building.vertices[t[0]], building.vertices[t[1]],
                                 building.vertices[t[2]]};
      Vector3d n = (world[1] - world[0]).cross(world[2] - world[0]);
      if (!(n.norm() > 0)) continue;  // degenerate
      n.normalize();
      faces->push_back({static_cast<int>(b), n, -n.dot(world[0])});
      ProjectTriangle(camera, world, static_cast<int>(faces->size()) - 1, tris);
    }
  }
  return num_culled_in;
}

// Nearest face per pixel centre of a W x H image, -1 = none (rows in stripes, each stripe's
// triangles in model order, so the result does not depend on the thread count).
std::vector<std::int32_t> NearestFaces(const std::vector<ScreenTriangle>& tris, int W, int H,
                                       int num_threads) {
  std::vector<std::int32_t> face(static_cast<std::size_t>(W) * H, -1);
  std::vector<float> key(face.size(), 0.0f);
  constexpr int kStripe = 16;
  const int stripes = (H + kStripe - 1) / kStripe;
  std::vector<std::vector<int>> bins(stripes);
  for (int i = 0; i < static_cast<int>(tris.size()); ++i)
    for (int s = tris[i].row0 / kStripe; s <= (tris[i].row1 - 1) / kStripe; ++s)
      bins[s].push_back(i);
  ParallelFor(0, stripes, 1, num_threads, [&](int s0, int s1) {
    for (int s = s0; s < s1; ++s) {
      const int r0 = s * kStripe, r1 = std::min(H, r0 + kStripe);
      for (int i : bins[s]) {
        const ScreenTriangle& t = tris[i];
        RasterizeTriangle(t, r0, r1, W, [&](int x, int y, double k) {
          const std::size_t p = static_cast<std::size_t>(y) * W + x;
          if (static_cast<float>(k) > key[p]) {
            key[p] = static_cast<float>(k);
            face[p] = t.id;
          }
        });
      }
    }
  });
  return face;
}

// The view's depth, up-ness and building per pixel and its visible buildings, from each pixel's
// nearest face: exact z-depth from the face's plane through the pixel centre.
void ShadeFaces(const CityModel& model, const std::vector<Face>& faces,
                const std::vector<std::int32_t>& face, ModelView* view) {
  const Camera& camera = view->camera;
  const int W = camera.width(), H = camera.height();
  const Vector3d up = model.transform.UpInSequence();
  view->depth.Reset(W, H, 1);
  view->up.Reset(W, H, 1);
  view->building.assign(face.size(), -1);
  const Matrix3d R = camera.R();
  const Vector3d C = camera.C();
  const Vector3d r00 = R * Vector3d(-camera.cx() / camera.fx(), -camera.cy() / camera.fy(), 1.0);
  const Vector3d rdx = R.col(0) / camera.fx(), rdy = R.col(1) / camera.fy();
  std::vector<ModelView::Visible> visible(model.buildings.size());
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      const std::size_t p = static_cast<std::size_t>(y) * W + x;
      if (face[p] < 0) continue;
      const Face& f = faces[face[p]];
      const Vector3d r = r00 + (x + 0.5) * rdx + (y + 0.5) * rdy;  // camera z component = 1
      const double t = -(f.normal.dot(C) + f.d) / f.normal.dot(r);
      if (!(t > 0 && std::isfinite(t))) continue;
      view->depth(x, y) = static_cast<float>(t);
      view->up(x, y) = static_cast<float>(std::abs(f.normal.dot(up)));
      view->building[p] = f.building;
      ModelView::Visible& v = visible[f.building];
      if (v.pixels == 0) {
        v.building = f.building;
        v.x0 = x;
        v.y0 = y;
        v.x1 = x + 1;
        v.y1 = y + 1;
      }
      ++v.pixels;
      v.x0 = std::min(v.x0, x);
      v.x1 = std::max(v.x1, x + 1);
      v.y1 = std::max(v.y1, y + 1);
    }
  }
  for (const ModelView::Visible& v : visible)
    if (v.pixels > 0) view->visible.push_back(v);
}

}  // namespace

ModelView RenderModel(const CityModel& model, const Camera& camera, int num_threads) {
  ModelView view;
  view.camera = camera;
  std::vector<Face> faces;
  std::vector<ScreenTriangle> tris;
  view.num_culled_in = ProjectModel(model, camera, &faces, &tris);
  const std::vector<std::int32_t> face =
      NearestFaces(tris, camera.width(), camera.height(), num_threads);
  ShadeFaces(model, faces, face, &view);
  return view;
}

internal::PixelBox internal::LiftedBox(const CityModel& model, const ModelView& view,
                                       const ModelView::Visible& v, double max_dh) {
  const CityBuilding& b = model.buildings[v.building];
  const Vector3d up = model.transform.UpInSequence() * model.transform.scale;
  double x0 = v.x0, y0 = v.y0, x1 = v.x1, y1 = v.y1;
  for (int c = 0; c < 8; ++c) {
    const Vector3d X((c & 1) ? b.bounds_max.x() : b.bounds_min.x(),
                     (c & 2) ? b.bounds_max.y() : b.bounds_min.y(),
                     (c & 4) ? b.bounds_max.z() : b.bounds_min.z());
    const auto p = view.camera.Project(X + max_dh * up);
    if (!p) continue;
    x0 = std::min(x0, p->x());
    x1 = std::max(x1, p->x());
    y0 = std::min(y0, p->y());
    y1 = std::max(y1, p->y());
  }
  // Whole pixels (a corner inside a pixel may still cover its centre), inside the view.
  return {std::max(0, static_cast<int>(std::floor(x0))),
          std::max(0, static_cast<int>(std::floor(y0))),
          std::min(view.depth.width(), static_cast<int>(std::ceil(x1))),
          std::min(view.depth.height(), static_cast<int>(std::ceil(y1)))};
}

std::vector<Roi> ModelGuidedRois(const CityModel& model, const ModelView& view, int width,
                                 int height, const ChangeOptions& options) {
  std::vector<Roi> rois;
  const Camera& cam = view.camera;
  const double sx = static_cast<double>(width) / cam.width();
  const double sy = static_cast<double>(height) / cam.height();
  const Vector3d up = model.transform.UpInSequence() * model.transform.scale;
  for (const ModelView::Visible& v : view.visible) {
    if (v.pixels < options.min_pixels) continue;
    const internal::PixelBox box = internal::LiftedBox(model, view, v, options.max_height_change_m);
    Roi r(box.x0 * sx, box.y0 * sy, box.x1 * sx, box.y1 * sy, 1.0f, "city model");
    r = r.Clipped(width, height);
    if (!r.empty()) rois.push_back(r);
  }
  return rois;
}

std::vector<Roi> AddModelGuidedRois(const std::vector<Roi>& detected,
                                    const std::vector<Roi>& model_rois) {
  std::vector<Roi> out = detected;
  for (const Roi& m : model_rois) {
    const bool covered = std::any_of(detected.begin(), detected.end(), [&](const Roi& d) {
      const double ix = std::max(0.0, std::min(d.x1, m.x1) - std::max(d.x0, m.x0));
      const double iy = std::max(0.0, std::min(d.y1, m.y1) - std::max(d.y0, m.y0));
      return ix * iy >= 0.9 * m.area();
    });
    if (!covered) out.push_back(m);
  }
  return out;
}

}  // namespace skysweep::change
