// Software rasteriser for synthetic towns: RGB image, exact z-depth and building instance masks.
// Own triangle rasteriser (z-buffer, near-plane clipping), sun + sky lighting with a shadow map,
// supersampling AA for the image only; depth and masks come from the pixel-centre sample.
//
// Ground truth conventions are those of core/camera.h: depth(i, j) is the z-depth of the surface
// seen through the pixel centre (i + 0.5, j + 0.5), so Camera::BackProject({i + 0.5, j + 0.5},
// depth(i, j)) lies on the surface (up to float rounding); 0 = nothing hit (sky).
// Output is identical on any thread count (fixed row stripes, no shared random state).
#pragma once

#include <cstdint>
#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "skysweep/core/camera.h"
#include "skysweep/core/error.h"
#include "skysweep/core/image.h"
#include "skysweep/synth/town.h"

namespace skysweep::synth {

// Image-only sensor effects (never applied to depth or masks).
struct SensorOptions {
  double exposure = 1.0;         // linear gain before tone mapping, (0, 8]
  double white_balance_r = 1.0;  // per-channel linear gains, (0, 4]
  double white_balance_b = 1.0;
  double noise_sigma = 0.0;      // std. dev. of additive Gaussian noise, 8-bit grey levels, [0, 50]
  double blur_sigma_px = 0.0;    // Gaussian blur of the final image, pixels, [0, 10] (0 = off)
  std::uint64_t noise_seed = 0;  // noise pattern (hashed per pixel: thread-count independent)

  FieldError Validate() const;
};

struct RenderOptions {
  // Supersampling factor per axis for the image, [1, 4]; depth and masks use the pixel centre.
  int supersampling = 2;
  // Sun azimuth (degrees clockwise from north, [0, 360)) and elevation ([5, 90]).
  double sun_azimuth_deg = 135.0;
  double sun_elevation_deg = 45.0;
  double sun_intensity = 1.0;   // relative to the sky light, [0, 4]
  double sky_intensity = 0.45;  // ambient sky light, [0, 2]
  bool shadows = true;          // cast shadows (shadow map)
  int shadow_map_size = 4096;   // texels per side, [256, 8192]
  double near_m = 0.5;          // near clipping plane, metres, > 0
  SensorOptions sensor;
  int num_threads = 0;  // 0 = DefaultNumThreads(); results do not depend on it

  FieldError Validate() const;
};

// A building's annotation in one frame (from the instance mask at pixel resolution).
struct BuildingBox {
  std::uint16_t instance = 0;          // building id (Town::buildings[instance - 1])
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // [x0, x1) x [y0, y1): exactly the visible mask pixels
  long long visible_pixels = 0;        // pixels of the mask with this id
  long long full_pixels = 0;     // pixels it would cover inside the image with nothing in front
  bool truncated = false;        // its unoccluded projection leaves the image
  double in_image_fraction = 1;  // unoccluded projected pixels inside the image / in total
  double visible_fraction = 1;   // visible_pixels / full_pixels
  bool ignore = false;           // COCO iscrowd/ignore (rules in synth.h: AnnotationRules)
};

struct RenderedFrame {
  std::string name;  // "000000.png" etc. (set by the callers that name frames)
  Camera camera;
  ImageU8 image;                   // RGB
  ImageF32 depth;                  // z-depth, metres, 0 = nothing hit
  ImageU16 instance_mask;          // building id, 0 = no building
  std::vector<BuildingBox> boxes;  // one per building with >= 1 visible pixel, sorted by id
};

// Rules for the ignore flag (tiny and mostly hidden buildings are kept, flagged).
struct AnnotationRules {
  long long min_visible_pixels = 64;  // fewer visible pixels -> ignore
  int min_box_side_px = 6;            // box narrower or lower -> ignore
  double min_visible_fraction = 0.3;  // more than 70 % hidden by other objects -> ignore
  // Share of the unoccluded projection inside the image below which -> ignore. 0 (the default)
  // labels a building by what the frame shows, however much of it lies outside: the large
  // buildings that a low oblique flight cuts at the border are the ones a detector must find.
  double min_in_image_fraction = 0.0;

  FieldError Validate() const;
};

// A reusable renderer for one town and one lighting setup (owns the shadow map).
class Renderer {
 public:
  static std::unique_ptr<Renderer> Create(const Town& town, const RenderOptions& options);
  virtual ~Renderer() = default;
  // Renders image, depth, mask and boxes (boxes flagged with `rules`). The town must outlive it.
  virtual RenderedFrame Render(const Camera& camera, const AnnotationRules& rules = {}) const = 0;
  // Same with other sensor effects (per-image jitter without rebuilding the shadow map).
  virtual RenderedFrame Render(const Camera& camera, const AnnotationRules& rules,
                               const SensorOptions& sensor) const = 0;
};

// One-shot convenience: Renderer::Create(town, options)->Render(camera).
RenderedFrame RenderFrame(const Town& town, const Camera& camera, const RenderOptions& options,
                          const AnnotationRules& rules = {});

void to_json(nlohmann::json& j, const SensorOptions& o);
void from_json(const nlohmann::json& j, SensorOptions& o);
void to_json(nlohmann::json& j, const RenderOptions& o);
void from_json(const nlohmann::json& j, RenderOptions& o);
void to_json(nlohmann::json& j, const AnnotationRules& o);
void from_json(const nlohmann::json& j, AnnotationRules& o);

}  // namespace skysweep::synth
