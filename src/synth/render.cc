// Software renderer of synthetic towns: z-buffer rasterisation at pixel centres, exact z-depth
// from the hit triangle's plane, supersampled shading (sun + sky, back-face shadow map), sensor
// effects, building instance masks and COCO-style boxes. No paper followed; the ground truth
// follows the conventions of core/camera.h exactly (depth at the pixel centre, z along the axis).
#include "skysweep/synth/render.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "materials.h"
#include "random.h"
#include "skysweep/core/error.h"
#include "skysweep/core/json_checked.h"
#include "skysweep/core/parallel.h"
#include "skysweep/synth/rasterizer.h"

namespace skysweep::synth {

using ::skysweep::internal::JsonValue;
using ::skysweep::internal::RejectUnknownKeys;

// ---------------------------------------------------------------------------------------------
// Options

FieldError SensorOptions::Validate() const {
  if (!(exposure > 0 && exposure <= 8)) {
    return InvalidField("exposure") << "= " << exposure << " must be in (0, 8]";
  }
  if (!(white_balance_r > 0 && white_balance_r <= 4)) {
    return InvalidField("white_balance_r") << "= " << white_balance_r << " must be in (0, 4]";
  }
  if (!(white_balance_b > 0 && white_balance_b <= 4)) {
    return InvalidField("white_balance_b") << "= " << white_balance_b << " must be in (0, 4]";
  }
  if (!(noise_sigma >= 0 && noise_sigma <= 50)) {
    return InvalidField("noise_sigma") << "= " << noise_sigma << " must be in [0, 50]";
  }
  if (!(blur_sigma_px >= 0 && blur_sigma_px <= 10)) {
    return InvalidField("blur_sigma_px") << "= " << blur_sigma_px << " must be in [0, 10]";
  }
  return {};
}

FieldError RenderOptions::Validate() const {
  if (supersampling < 1 || supersampling > 4) {
    return InvalidField("supersampling") << "= " << supersampling << " must be in [1, 4]";
  }
  if (!(sun_azimuth_deg >= 0 && sun_azimuth_deg < 360)) {
    return InvalidField("sun_azimuth_deg") << "= " << sun_azimuth_deg << " must be in [0, 360)";
  }
  if (!(sun_elevation_deg >= 5 && sun_elevation_deg <= 90)) {
    return InvalidField("sun_elevation_deg") << "= " << sun_elevation_deg << " must be in [5, 90]";
  }
  if (!(sun_intensity >= 0 && sun_intensity <= 4)) {
    return InvalidField("sun_intensity") << "= " << sun_intensity << " must be in [0, 4]";
  }
  if (!(sky_intensity >= 0 && sky_intensity <= 2)) {
    return InvalidField("sky_intensity") << "= " << sky_intensity << " must be in [0, 2]";
  }
  if (shadow_map_size < 256 || shadow_map_size > 8192) {
    return InvalidField("shadow_map_size") << "= " << shadow_map_size << " must be in [256, 8192]";
  }
  if (!(near_m > 0 && near_m < 1000)) {
    return InvalidField("near_m") << "= " << near_m << " must be in (0, 1000)";
  }
  if (num_threads < 0) {
    return InvalidField("num_threads") << "= " << num_threads << " must be >= 0";
  }
  return sensor.Validate().Prefixed("sensor");
}

FieldError AnnotationRules::Validate() const {
  if (min_visible_pixels < 1) {
    return InvalidField("min_visible_pixels") << "= " << min_visible_pixels << " must be >= 1";
  }
  if (min_box_side_px < 1) {
    return InvalidField("min_box_side_px") << "= " << min_box_side_px << " must be >= 1";
  }
  if (!(min_visible_fraction >= 0 && min_visible_fraction <= 1)) {
    return InvalidField("min_visible_fraction")
           << "= " << min_visible_fraction << " must be in [0, 1]";
  }
  if (!(min_in_image_fraction >= 0 && min_in_image_fraction <= 1)) {
    return InvalidField("min_in_image_fraction")
           << "= " << min_in_image_fraction << " must be in [0, 1]";
  }
  return {};
}

void to_json(nlohmann::json& j, const SensorOptions& o) {
  j = nlohmann::json{{"exposure", o.exposure},
                     {"white_balance_r", o.white_balance_r},
                     {"white_balance_b", o.white_balance_b},
                     {"noise_sigma", o.noise_sigma},
                     {"blur_sigma_px", o.blur_sigma_px},
                     {"noise_seed", o.noise_seed}};
}
void from_json(const nlohmann::json& j, SensorOptions& o) {
  SensorOptions d;
  RejectUnknownKeys(j, nlohmann::json(d), "sensor option");
  o.exposure = JsonValue(j, "exposure", d.exposure);
  o.white_balance_r = JsonValue(j, "white_balance_r", d.white_balance_r);
  o.white_balance_b = JsonValue(j, "white_balance_b", d.white_balance_b);
  o.noise_sigma = JsonValue(j, "noise_sigma", d.noise_sigma);
  o.blur_sigma_px = JsonValue(j, "blur_sigma_px", d.blur_sigma_px);
  o.noise_seed = JsonValue(j, "noise_seed", d.noise_seed);
}
// num_threads is deliberately not serialised: outputs do not depend on it.
void to_json(nlohmann::json& j, const RenderOptions& o) {
  j = nlohmann::json{{"supersampling", o.supersampling},
                     {"sun_azimuth_deg", o.sun_azimuth_deg},
                     {"sun_elevation_deg", o.sun_elevation_deg},
                     {"sun_intensity", o.sun_intensity},
                     {"sky_intensity", o.sky_intensity},
                     {"shadows", o.shadows},
                     {"shadow_map_size", o.shadow_map_size},
                     {"near_m", o.near_m},
                     {"sensor", o.sensor}};
}
void from_json(const nlohmann::json& j, RenderOptions& o) {
  RenderOptions d;
  RejectUnknownKeys(j, nlohmann::json(d), "render option");
  o.supersampling = JsonValue(j, "supersampling", d.supersampling);
  o.sun_azimuth_deg = JsonValue(j, "sun_azimuth_deg", d.sun_azimuth_deg);
  o.sun_elevation_deg = JsonValue(j, "sun_elevation_deg", d.sun_elevation_deg);
  o.sun_intensity = JsonValue(j, "sun_intensity", d.sun_intensity);
  o.sky_intensity = JsonValue(j, "sky_intensity", d.sky_intensity);
  o.shadows = JsonValue(j, "shadows", d.shadows);
  o.shadow_map_size = JsonValue(j, "shadow_map_size", d.shadow_map_size);
  o.near_m = JsonValue(j, "near_m", d.near_m);
  if (j.contains("sensor")) o.sensor = j.at("sensor").get<SensorOptions>();
}
void to_json(nlohmann::json& j, const AnnotationRules& o) {
  j = nlohmann::json{{"min_visible_pixels", o.min_visible_pixels},
                     {"min_box_side_px", o.min_box_side_px},
                     {"min_visible_fraction", o.min_visible_fraction},
                     {"min_in_image_fraction", o.min_in_image_fraction}};
}
void from_json(const nlohmann::json& j, AnnotationRules& o) {
  AnnotationRules d;
  RejectUnknownKeys(j, nlohmann::json(d), "annotation rule");
  o.min_visible_pixels = JsonValue(j, "min_visible_pixels", d.min_visible_pixels);
  o.min_box_side_px = JsonValue(j, "min_box_side_px", d.min_box_side_px);
  o.min_visible_fraction = JsonValue(j, "min_visible_fraction", d.min_visible_fraction);
  o.min_in_image_fraction = JsonValue(j, "min_in_image_fraction", d.min_in_image_fraction);
}

// ---------------------------------------------------------------------------------------------
// Renderer

namespace {

using internal::RasterizeTriangle;
using internal::ScreenTriangle;
using internal::SetRowRange;
using V3f = Eigen::Vector3f;

constexpr int kStripeRows = 16;

// Bins triangles into fixed stripes of `stripe_rows` rows and, per stripe, rasterises them into a
// depth-tested id buffer (nearest triangle per pixel, -1 = none; larger key = nearer), then calls
// fn(row0, row1, ids, keys) with the stripe's buffers (row-major, `width` wide, thread-local
// scratch reused across stripes). Stripes are fixed and processed in triangle order, so the
// result does not depend on the thread count.
template <typename Fn>
void RasterizeStripes(const std::vector<ScreenTriangle>& tris, int width, int height,
                      int stripe_rows, int num_threads, Fn&& fn) {
  const int stripes = (height + stripe_rows - 1) / stripe_rows;
  std::vector<std::vector<int>> bins(stripes);
  for (int i = 0; i < static_cast<int>(tris.size()); ++i) {
    const ScreenTriangle& t = tris[i];
    if (t.row0 >= t.row1) continue;
    for (int s = t.row0 / stripe_rows; s <= (t.row1 - 1) / stripe_rows; ++s) bins[s].push_back(i);
  }
  ParallelFor(0, stripes, 1, num_threads, [&](int s0, int s1) {
    thread_local std::vector<std::int32_t> ids;
    thread_local std::vector<float> keys;
    for (int s = s0; s < s1; ++s) {
      const int r0 = s * stripe_rows, r1 = std::min(height, r0 + stripe_rows);
      const std::size_t n = static_cast<std::size_t>(width) * (r1 - r0);
      ids.assign(n, -1);
      keys.assign(n, -std::numeric_limits<float>::infinity());
      for (int i : bins[s]) {
        const ScreenTriangle& t = tris[i];
        RasterizeTriangle(t, r0, r1, width, [&](int x, int y, double key) {
          const std::size_t k = static_cast<std::size_t>(y - r0) * width + x;
          const float kf = static_cast<float>(key);
          if (kf > keys[k]) {
            keys[k] = kf;
            ids[k] = t.id;
          }
        });
      }
      fn(r0, r1, ids.data(), keys.data());
    }
  });
}

// Whole-image id buffer (for the pixel-centre pass) and key buffer (shadow map).
struct IdBuffer {
  int width = 0, height = 0;
  std::vector<std::int32_t> id;
  std::vector<float> key;
};

void RasterizeIds(const std::vector<ScreenTriangle>& tris, int width, int height, int num_threads,
                  IdBuffer* out, bool keep_ids = true) {
  out->width = width;
  out->height = height;
  if (keep_ids) out->id.resize(static_cast<std::size_t>(width) * height);
  out->key.resize(static_cast<std::size_t>(width) * height);
  RasterizeStripes(tris, width, height, kStripeRows, num_threads,
                   [&](int r0, int r1, const std::int32_t* ids, const float* keys) {
                     const std::size_t off = static_cast<std::size_t>(r0) * width;
                     const std::size_t n = static_cast<std::size_t>(r1 - r0) * width;
                     if (keep_ids) std::copy(ids, ids + n, out->id.begin() + off);
                     std::copy(keys, keys + n, out->key.begin() + off);
                   });
}

inline float SrgbEncode(float x) {
  return x <= 0.0031308f ? 12.92f * x : 1.055f * std::pow(x, 1 / 2.4f) - 0.055f;
}

class RendererImpl final : public Renderer {
 public:
  RendererImpl(const Town& town, const RenderOptions& options) : town_(town), o_(options) {
    ThrowIfInvalid(options.Validate().Prefixed("render"));
    tris_ = town.triangles;
    num_town_tris_ = static_cast<int>(tris_.size());
    // Ground: one square (two triangles) at z = 0; material looked up per point.
    const float e = static_cast<float>(0.5 * town.ground.extent_m);
    SceneTriangle g;
    g.material = Material::kGrass;
    g.v[0] = V3f(-e, -e, 0);
    g.v[1] = V3f(e, -e, 0);
    g.v[2] = V3f(e, e, 0);
    tris_.push_back(g);
    g.v[1] = V3f(e, e, 0);
    g.v[2] = V3f(-e, e, 0);
    tris_.push_back(g);
    normal_.resize(tris_.size());
    plane_d_.resize(tris_.size());
    for (std::size_t i = 0; i < tris_.size(); ++i) {
      const Vector3d a = tris_[i].v[0].cast<double>(), b = tris_[i].v[1].cast<double>(),
                     c = tris_[i].v[2].cast<double>();
      Vector3d n = (b - a).cross(c - a);
      const double len = n.norm();
      n = len > 0 ? Vector3d(n / len) : Vector3d(0, 0, 1);
      normal_[i] = n;
      plane_d_[i] = -n.dot(a);
    }
    building_tris_.resize(town.buildings.size());
    for (int i = 0; i < num_town_tris_; ++i)
      if (tris_[i].instance > 0 && tris_[i].instance <= building_tris_.size())
        building_tris_[tris_[i].instance - 1].push_back(i);
    const double az = o_.sun_azimuth_deg * M_PI / 180, el = o_.sun_elevation_deg * M_PI / 180;
    sun_ = Vector3d(std::sin(az) * std::cos(el), std::cos(az) * std::cos(el), std::sin(el));
    if (o_.shadows) BuildShadowMap();
  }

  RenderedFrame Render(const Camera& camera, const AnnotationRules& rules) const override {
    return Render(camera, rules, o_.sensor);
  }

  RenderedFrame Render(const Camera& camera, const AnnotationRules& rules,
                       const SensorOptions& sensor) const override {
    ThrowIfInvalid(rules.Validate().Prefixed("rules"));
    ThrowIfInvalid(sensor.Validate().Prefixed("sensor"));
    RenderedFrame f;
    f.camera = camera;
    const int W = camera.width(), H = camera.height();
    const int threads = o_.num_threads;
    const int s = o_.supersampling;

    // Centre samples: depth, mask.
    IdBuffer centre;
    RasterizeIds(Project(camera, 1.0, nullptr), W, H, threads, &centre);
    f.depth.Reset(W, H, 1);
    f.instance_mask.Reset(W, H, 1);
    const Vector3d C = camera.C();
    const Matrix3d R = camera.R();
    const Vector3d r00 = R * Vector3d(-camera.cx() / camera.fx(), -camera.cy() / camera.fy(), 1.0);
    const Vector3d rdx = R.col(0) / camera.fx(), rdy = R.col(1) / camera.fy();
    ParallelFor(0, H, 16, threads, [&](int y0, int y1) {
      for (int y = y0; y < y1; ++y) {
        float* drow = f.depth.Row(y);
        std::uint16_t* mrow = f.instance_mask.Row(y);
        for (int x = 0; x < W; ++x) {
          const int id = centre.id[static_cast<std::size_t>(y) * W + x];
          if (id < 0) continue;
          const Vector3d r = r00 + (x + 0.5) * rdx + (y + 0.5) * rdy;  // camera z component = 1
          const double t = -(normal_[id].dot(C) + plane_d_[id]) / normal_[id].dot(r);
          drow[x] = t > 0 && std::isfinite(t) ? static_cast<float>(t) : 0.0f;
          mrow[x] = tris_[id].instance;
        }
      }
    });

    // Supersampled shading, stripe by stripe (8 output rows each) straight from the stripe's
    // id buffer: no full-size supersampled buffers.
    std::vector<float> linear(static_cast<std::size_t>(W) * H * 3);
    const Camera ss_camera = s > 1 ? camera.Scaled(s) : camera;
    RasterizeStripes(Project(ss_camera, 1.0, nullptr), W * s, H * s, 8 * s, threads,
                     [&](int r0, int r1, const std::int32_t* ids, const float*) {
                       Shade(ss_camera, ids, r0, r1, s, W, &linear);
                     });
    f.image = PostProcess(linear, W, H, sensor);
    f.boxes = Boxes(camera, f.instance_mask, rules);
    return f;
  }

 private:
  // Screen triangles of all (or the listed) scene triangles for `camera`: back faces culled,
  // clipped at the near plane, key = 1/z. Ids index tris_.
  std::vector<ScreenTriangle> Project(const Camera& camera, double, const std::vector<int>* subset,
                                      bool cull_outside = true, bool cull_back = true) const {
    std::vector<ScreenTriangle> out;
    const Matrix3d Rt = camera.R().transpose();
    const Vector3d C = camera.C();
    const double fx = camera.fx(), fy = camera.fy(), cx = camera.cx(), cy = camera.cy();
    const int W = camera.width(), H = camera.height();
    const double near = o_.near_m;
    const int n = subset ? static_cast<int>(subset->size()) : static_cast<int>(tris_.size());
    out.reserve(n / 2 + 16);
    for (int k = 0; k < n; ++k) {
      const int i = subset ? (*subset)[k] : k;
      const SceneTriangle& tri = tris_[i];
      if (cull_back && normal_[i].dot(C) + plane_d_[i] <= 0) continue;  // camera behind the face
      Vector3d p[3];
      for (int v = 0; v < 3; ++v) p[v] = Rt * (tri.v[v].cast<double>() - C);
      Vector3d poly[4];
      const int m = internal::ClipToNearPlane(p, near, poly);
      if (m == 0) continue;
      double sx[4], sy[4], key[4];
      double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300;
      for (int v = 0; v < m; ++v) {
        const double iz = 1.0 / poly[v].z();
        sx[v] = fx * poly[v].x() * iz + cx;
        sy[v] = fy * poly[v].y() * iz + cy;
        key[v] = iz;
        xmin = std::min(xmin, sx[v]);
        xmax = std::max(xmax, sx[v]);
        ymin = std::min(ymin, sy[v]);
        ymax = std::max(ymax, sy[v]);
      }
      if (cull_outside && (xmax < 0 || ymax < 0 || xmin > W || ymin > H)) continue;
      for (int v = 1; v + 1 < m; ++v) {
        ScreenTriangle st;
        const int idx[3] = {0, v, v + 1};
        for (int q = 0; q < 3; ++q) {
          st.x[q] = sx[idx[q]];
          st.y[q] = sy[idx[q]];
          st.key[q] = key[idx[q]];
        }
        st.id = i;
        SetRowRange(&st, H);
        out.push_back(st);
      }
    }
    return out;
  }

  void BuildShadowMap() {
    // Orthographic light frame: w along the light (from the sun down), a and b across it.
    w_ = -sun_;
    Vector3d a = w_.cross(Vector3d(0, 0, 1));
    if (a.norm() < 1e-6) a = Vector3d(1, 0, 0);
    a_ = a.normalized();
    b_ = w_.cross(a_).normalized();
    double amin = 1e300, amax = -1e300, bmin = 1e300, bmax = -1e300;
    for (int i = 0; i < num_town_tris_; ++i)
      for (int v = 0; v < 3; ++v) {
        const Vector3d p = tris_[i].v[v].cast<double>();
        amin = std::min(amin, a_.dot(p));
        amax = std::max(amax, a_.dot(p));
        bmin = std::min(bmin, b_.dot(p));
        bmax = std::max(bmax, b_.dot(p));
      }
    if (num_town_tris_ == 0) return;
    map_size_ = o_.shadow_map_size;
    texel_ = std::max({(amax - amin) / map_size_, (bmax - bmin) / map_size_, 0.02});
    a0_ = amin - texel_;
    b0_ = bmin - texel_;
    std::vector<ScreenTriangle> st;
    st.reserve(num_town_tris_ / 2);
    for (int i = 0; i < num_town_tris_; ++i) {
      if (normal_[i].dot(sun_) >= 0) continue;  // back faces only (no acne on lit faces)
      ScreenTriangle t;
      for (int v = 0; v < 3; ++v) {
        const Vector3d p = tris_[i].v[v].cast<double>();
        t.x[v] = (a_.dot(p) - a0_) / texel_;
        t.y[v] = (b_.dot(p) - b0_) / texel_;
        t.key[v] = -w_.dot(p);
      }
      t.id = i;
      SetRowRange(&t, map_size_);
      st.push_back(t);
    }
    IdBuffer buf;
    RasterizeIds(st, map_size_, map_size_, o_.num_threads, &buf, /*keep_ids=*/false);
    shadow_key_ = std::move(buf.key);  // -infinity = nothing
  }

  // Fraction of sun light reaching X (bilinear percentage-closer filter).
  float SunVisibility(const Vector3d& X) const {
    if (shadow_key_.empty()) return 1.0f;
    const double u = (a_.dot(X) - a0_) / texel_ - 0.5, v = (b_.dot(X) - b0_) / texel_ - 0.5;
    const double key = -w_.dot(X);
    const double bias = 0.05 + 1.5 * texel_;
    const int iu = static_cast<int>(std::floor(u)), iv = static_cast<int>(std::floor(v));
    const double fu = u - iu, fv = v - iv;
    double lit = 0;
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx) {
        const int x = iu + dx, y = iv + dy;
        bool l = true;
        if (x >= 0 && y >= 0 && x < map_size_ && y < map_size_) {
          const float mk = shadow_key_[static_cast<std::size_t>(y) * map_size_ + x];
          l = !(mk > key + bias);  // an occluder nearer the sun than X
        }
        if (l) lit += (dx ? fu : 1 - fu) * (dy ? fv : 1 - fv);
      }
    return static_cast<float>(lit);
  }

  V3f ShadeSample(int id, const Vector3d& C, const Vector3d& r) const {
    if (id < 0) {  // sky
      const double el = r.normalized().z();
      const float t = static_cast<float>(std::clamp(el * 3.0, 0.0, 1.0));
      return V3f(0.80f, 0.84f, 0.90f) * (1 - t) + V3f(0.30f, 0.45f, 0.80f) * t;
    }
    const Vector3d& n = normal_[id];
    const double t = -(n.dot(C) + plane_d_[id]) / n.dot(r);
    const Vector3d X = C + t * r;
    const SceneTriangle& tri = tris_[id];
    internal::SurfacePoint sp;
    sp.X = X.cast<float>();
    sp.n = n.cast<float>();
    sp.material = tri.material;
    sp.seed = tri.object_seed;
    sp.u = tri.u_axis.dot(sp.X) + tri.u_offset;
    sp.v = tri.v_axis.dot(sp.X) + tri.v_offset;
    GroundPatch patch;
    if (id >= num_town_tris_) {
      patch = town_.GroundAt(X.x(), X.y());
      sp.patch = &patch;
      sp.material = patch.material;
    }
    const V3f albedo = internal::Albedo(sp);
    const double cos_sun = n.dot(sun_);
    float direct = 0;
    if (cos_sun > 0) direct = static_cast<float>(cos_sun) * (o_.shadows ? SunVisibility(X) : 1.0f);
    const float sky = static_cast<float>(0.6 + 0.4 * n.z());
    const V3f light =
        V3f(1.0f, 0.95f, 0.86f) * (2.0f * static_cast<float>(o_.sun_intensity) * direct) +
        V3f(0.60f, 0.70f, 0.90f) * (2.0f * static_cast<float>(o_.sky_intensity) * sky);
    return albedo.cwiseProduct(light);
  }

  // Shades output rows [r0 / s, r1 / s) from the supersampled ids of rows [r0, r1).
  void Shade(const Camera& ss_camera, const std::int32_t* ids, int r0, int r1, int s, int W,
             std::vector<float>* linear) const {
    const Vector3d C = ss_camera.C();
    const Matrix3d R = ss_camera.R();
    const Vector3d r00 =
        R * Vector3d(-ss_camera.cx() / ss_camera.fx(), -ss_camera.cy() / ss_camera.fy(), 1.0);
    const Vector3d rdx = R.col(0) / ss_camera.fx(), rdy = R.col(1) / ss_camera.fy();
    const int SW = W * s;
    const float inv = 1.0f / (s * s);
    for (int y = r0 / s; y < r1 / s; ++y) {
      for (int x = 0; x < W; ++x) {
        V3f acc = V3f::Zero();
        for (int b = 0; b < s; ++b) {
          const int sy = y * s + b;
          for (int a = 0; a < s; ++a) {
            const int sx = x * s + a;
            const int id = ids[static_cast<std::size_t>(sy - r0) * SW + sx];
            const Vector3d r = r00 + (sx + 0.5) * rdx + (sy + 0.5) * rdy;
            acc += ShadeSample(id, C, r);
          }
        }
        float* out = &(*linear)[(static_cast<std::size_t>(y) * W + x) * 3];
        out[0] = acc.x() * inv;
        out[1] = acc.y() * inv;
        out[2] = acc.z() * inv;
      }
    }
  }

  ImageU8 PostProcess(std::vector<float>& linear, int W, int H, const SensorOptions& so) const {
    const float gain[3] = {static_cast<float>(so.exposure * so.white_balance_r),
                           static_cast<float>(so.exposure),
                           static_cast<float>(so.exposure * so.white_balance_b)};
    // Tone map (1 - exp(-x)) and sRGB encode, to [0, 255].
    ParallelFor(0, H, 32, o_.num_threads, [&](int y0, int y1) {
      for (std::size_t k = static_cast<std::size_t>(y0) * W * 3;
           k < static_cast<std::size_t>(y1) * W * 3; ++k) {
        const float x = linear[k] * gain[k % 3];
        linear[k] = 255.0f * SrgbEncode(1.0f - std::exp(-1.6f * x));
      }
    });
    if (so.blur_sigma_px > 0) Blur(&linear, W, H, static_cast<float>(so.blur_sigma_px));
    ImageU8 img(W, H, 3);
    const float sigma = static_cast<float>(so.noise_sigma);
    const std::uint32_t nseed = static_cast<std::uint32_t>(internal::Mix64(so.noise_seed));
    ParallelFor(0, H, 32, o_.num_threads, [&](int y0, int y1) {
      for (int y = y0; y < y1; ++y) {
        std::uint8_t* row = img.Row(y);
        for (int x = 0; x < W * 3; ++x) {
          float v = linear[static_cast<std::size_t>(y) * W * 3 + x];
          if (sigma > 0) {
            const std::uint32_t h1 = internal::Hash2(x, y, nseed),
                                h2 = internal::Hash32(h1 ^ 0x68bc21ebu);
            const float u1 = std::max(internal::HashToUnit(h1), 1e-7f),
                        u2 = internal::HashToUnit(h2);
            v += sigma * std::sqrt(-2.0f * std::log(u1)) * std::cos(6.2831853f * u2);
          }
          row[x] = static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
        }
      }
    });
    return img;
  }

  void Blur(std::vector<float>* img, int W, int H, float sigma) const {
    const int r = std::max(1, static_cast<int>(std::ceil(3 * sigma)));
    std::vector<float> k(2 * r + 1);
    float sum = 0;
    for (int i = -r; i <= r; ++i) sum += k[i + r] = std::exp(-0.5f * i * i / (sigma * sigma));
    for (float& v : k) v /= sum;
    std::vector<float> tmp(img->size());
    ParallelFor(0, H, 32, o_.num_threads, [&](int y0, int y1) {
      for (int y = y0; y < y1; ++y)
        for (int x = 0; x < W; ++x)
          for (int c = 0; c < 3; ++c) {
            float acc = 0;
            for (int i = -r; i <= r; ++i) {
              const int xx = std::clamp(x + i, 0, W - 1);
              acc += k[i + r] * (*img)[(static_cast<std::size_t>(y) * W + xx) * 3 + c];
            }
            tmp[(static_cast<std::size_t>(y) * W + x) * 3 + c] = acc;
          }
    });
    ParallelFor(0, H, 32, o_.num_threads, [&](int y0, int y1) {
      for (int y = y0; y < y1; ++y)
        for (int x = 0; x < W; ++x)
          for (int c = 0; c < 3; ++c) {
            float acc = 0;
            for (int i = -r; i <= r; ++i) {
              const int yy = std::clamp(y + i, 0, H - 1);
              acc += k[i + r] * tmp[(static_cast<std::size_t>(yy) * W + x) * 3 + c];
            }
            (*img)[(static_cast<std::size_t>(y) * W + x) * 3 + c] = acc;
          }
    });
  }

  std::vector<BuildingBox> Boxes(const Camera& camera, const ImageU16& mask,
                                 const AnnotationRules& rules) const {
    const int W = camera.width(), H = camera.height();
    const int nb = static_cast<int>(town_.buildings.size());
    std::vector<BuildingBox> boxes(nb);
    for (int k = 0; k < nb; ++k) {
      boxes[k].instance = static_cast<std::uint16_t>(k + 1);
      boxes[k].x0 = W;
      boxes[k].y0 = H;
      boxes[k].x1 = boxes[k].y1 = 0;
    }
    for (int y = 0; y < H; ++y) {
      const std::uint16_t* row = mask.Row(y);
      for (int x = 0; x < W; ++x) {
        const int id = row[x];
        if (id == 0 || id > nb) continue;
        BuildingBox& b = boxes[id - 1];
        ++b.visible_pixels;
        b.x0 = std::min(b.x0, x);
        b.y0 = std::min(b.y0, y);
        b.x1 = std::max(b.x1, x + 1);
        b.y1 = std::max(b.y1, y + 1);
      }
    }
    std::vector<int> visible;
    for (int k = 0; k < nb; ++k)
      if (boxes[k].visible_pixels > 0) visible.push_back(k);
    ParallelFor(0, static_cast<int>(visible.size()), 1, o_.num_threads, [&](int i0, int i1) {
      for (int i = i0; i < i1; ++i) Coverage(camera, visible[i], rules, &boxes[visible[i]]);
    });
    std::vector<BuildingBox> out;
    for (int k : visible) out.push_back(boxes[k]);
    (void)W;
    return out;
  }

  // Unoccluded coverage of one building: pixels inside the image, and the fraction of its whole
  // projection (sampled on a coarser grid when huge) that lies inside the image.
  void Coverage(const Camera& camera, int k, const AnnotationRules& rules, BuildingBox* box) const {
    const int W = camera.width(), H = camera.height();
    std::vector<ScreenTriangle> st = Project(camera, 1.0, &building_tris_[k], false, true);
    double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300;
    for (const ScreenTriangle& t : st)
      for (int v = 0; v < 3; ++v) {
        xmin = std::min(xmin, t.x[v]);
        xmax = std::max(xmax, t.x[v]);
        ymin = std::min(ymin, t.y[v]);
        ymax = std::max(ymax, t.y[v]);
      }
    // In-image coverage at pixel resolution over the clipped bounding box.
    const int cx0 = std::max(0, static_cast<int>(std::floor(xmin))),
              cy0 = std::max(0, static_cast<int>(std::floor(ymin)));
    const int cx1 = std::min(W, static_cast<int>(std::ceil(xmax)) + 1),
              cy1 = std::min(H, static_cast<int>(std::ceil(ymax)) + 1);
    long long full = 0;
    if (cx1 > cx0 && cy1 > cy0) {
      const int bw = cx1 - cx0, bh = cy1 - cy0;
      std::vector<std::uint8_t> bits(static_cast<std::size_t>(bw) * bh, 0);
      for (ScreenTriangle t : st) {
        for (int v = 0; v < 3; ++v) {
          t.x[v] -= cx0;
          t.y[v] -= cy0;
        }
        SetRowRange(&t, bh);
        RasterizeTriangle(t, 0, bh, bw, [&](int x, int y, double) {
          bits[static_cast<std::size_t>(y) * bw + x] = 1;
        });
      }
      for (std::uint8_t b : bits) full += b;
    }
    box->full_pixels = std::max(full, box->visible_pixels);
    box->visible_fraction = static_cast<double>(box->visible_pixels) / box->full_pixels;
    box->truncated = xmin < 0 || ymin < 0 || xmax > W || ymax > H;
    box->in_image_fraction = 1.0;
    if (box->truncated) {
      // Whole projection on a grid of step `step` px (bounded to 40 image sizes around it).
      const double gx0 = std::max(xmin, -20.0 * W), gx1 = std::min(xmax, 21.0 * W);
      const double gy0 = std::max(ymin, -20.0 * H), gy1 = std::min(ymax, 21.0 * H);
      const double area = (gx1 - gx0) * (gy1 - gy0);
      const double step = std::max(1.0, std::ceil(std::sqrt(area / 4e6)));
      const int gw = static_cast<int>(std::ceil((gx1 - gx0) / step)) + 1;
      const int gh = static_cast<int>(std::ceil((gy1 - gy0) / step)) + 1;
      std::vector<std::uint8_t> bits(static_cast<std::size_t>(gw) * gh, 0);
      for (ScreenTriangle t : st) {
        for (int v = 0; v < 3; ++v) {
          t.x[v] = (t.x[v] - gx0) / step;
          t.y[v] = (t.y[v] - gy0) / step;
        }
        SetRowRange(&t, gh);
        RasterizeTriangle(t, 0, gh, gw, [&](int x, int y, double) {
          bits[static_cast<std::size_t>(y) * gw + x] = 1;
        });
      }
      long long total = 0, inside = 0;
      for (int y = 0; y < gh; ++y)
        for (int x = 0; x < gw; ++x) {
          if (!bits[static_cast<std::size_t>(y) * gw + x]) continue;
          ++total;
          const double px = gx0 + (x + 0.5) * step, py = gy0 + (y + 0.5) * step;
          inside += px >= 0 && py >= 0 && px < W && py < H;
        }
      box->in_image_fraction = total > 0 ? static_cast<double>(inside) / total : 1.0;
    }
    box->ignore = box->visible_pixels < rules.min_visible_pixels ||
                  box->x1 - box->x0 < rules.min_box_side_px ||
                  box->y1 - box->y0 < rules.min_box_side_px ||
                  box->visible_fraction < rules.min_visible_fraction ||
                  box->in_image_fraction < rules.min_in_image_fraction;
  }

  const Town& town_;
  RenderOptions o_;
  std::vector<SceneTriangle> tris_;  // town triangles, then the two ground triangles
  int num_town_tris_ = 0;
  std::vector<Vector3d> normal_;  // unit normals (from the winding: outward)
  std::vector<double> plane_d_;   // n . X + d = 0
  std::vector<std::vector<int>> building_tris_;
  Vector3d sun_ = Vector3d(0, 0, 1);
  // Shadow map: texel (i, j) covers a in [a0 + i texel, ...), b likewise; key = -w . X (max kept).
  Vector3d w_, a_, b_;
  double a0_ = 0, b0_ = 0, texel_ = 1;
  int map_size_ = 0;
  std::vector<float> shadow_key_;
};

}  // namespace

std::unique_ptr<Renderer> Renderer::Create(const Town& town, const RenderOptions& options) {
  return std::make_unique<RendererImpl>(town, options);
}

RenderedFrame RenderFrame(const Town& town, const Camera& camera, const RenderOptions& options,
                          const AnnotationRules& rules) {
  return Renderer::Create(town, options)->Render(camera, rules);
}

}  // namespace skysweep::synth
