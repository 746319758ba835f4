// `skysweep synth views|flight|dataset`: synthetic oblique aerial data with exact ground truth
// (images, COLMAP model, z-depth PFM, 16-bit instance masks, COCO boxes, scene.json).
// Parses arguments into a SynthRequest and calls RunSynth.
#include "skysweep/synth/synth.h"

#include <CLI/CLI.hpp>
#include <iostream>
#include <string>
#include <utility>

#include "commands/cli_parse.h"
#include "commands/commands.h"
#include "skysweep/core/error.h"
#include "skysweep/core/parallel.h"

namespace skysweep::apps {
namespace {

using namespace skysweep::synth;

void AddTown(CLI::App* c, TownOptions* t) {
  c->add_option("--town-size", t->size_m, "side of the built-up square, metres [100, 3000]")
      ->capture_default_str();
  c->add_option("--density", t->density, "share of blocks with buildings [0, 1]")
      ->capture_default_str();
  c->add_option("--min-storeys", t->min_storeys, "apartment blocks: fewest storeys [1, 20]")
      ->capture_default_str();
  c->add_option("--max-storeys", t->max_storeys, "apartment blocks: most storeys [1, 20]")
      ->capture_default_str();
  c->add_option("--vegetation", t->vegetation, "share of trees and hedges [0, 1]")
      ->capture_default_str();
  c->add_option("--cars", t->cars_per_100m, "cars per 100 m of road [0, 40]")
      ->capture_default_str();
}

void AddRender(CLI::App* c, RenderOptions* r, bool* no_shadows) {
  c->add_option("--supersampling", r->supersampling, "samples per pixel and axis [1, 4]")
      ->capture_default_str();
  c->add_option("--sun-azimuth", r->sun_azimuth_deg, "degrees clockwise from north [0, 360)")
      ->capture_default_str();
  c->add_option("--sun-elevation", r->sun_elevation_deg, "degrees [5, 90]")->capture_default_str();
  c->add_flag("--no-shadows", *no_shadows, "disable cast shadows");
  c->add_option("--exposure", r->sensor.exposure, "sensor gain (0, 8]")->capture_default_str();
  c->add_option("--noise", r->sensor.noise_sigma, "sensor noise sigma, grey levels [0, 50]")
      ->capture_default_str();
  c->add_option("--blur", r->sensor.blur_sigma_px, "optical blur sigma, pixels [0, 10]")
      ->capture_default_str();
  c->add_option("--threads", r->num_threads,
                "worker threads (0 = all cores); outputs do not depend on it")
      ->capture_default_str();
}

// `synth views`: the paper's protocol.
CLI::App* AddViews(CLI::App* app, ViewsOptions* options, bool* no_shadows) {
  ViewsOptions& views = *options;
  CLI::App* v = app->add_subcommand(
      "views", "the paper's protocol: off-nadir {0,30,60} deg x distance {100..300} m per scene");
  v->add_option("--scenes", views.scenes, "number of towns (seeds SEED, SEED+1, ...)")
      ->capture_default_str();
  v->add_option("--width", views.width, "image width, pixels")->capture_default_str();
  v->add_option("--height", views.height, "image height, pixels")->capture_default_str();
  v->add_option("--hfov", views.hfov_deg, "horizontal field of view, degrees")
      ->capture_default_str();
  v->add_option("--off-nadir", views.off_nadir_deg, "off-nadir angles, degrees")
      ->capture_default_str();
  v->add_option("--distances", views.distance_m, "viewing distances, metres")
      ->capture_default_str();
  AddTown(v, &views.town);
  AddRender(v, &views.render, no_shadows);
  return v;
}

// `synth flight`: a continuous flight; `format` is "png" or "jpg".
CLI::App* AddFlight(CLI::App* app, FlightOptions* options, std::string* format, bool* no_shadows) {
  FlightOptions& flight = *options;
  CLI::App* f = app->add_subcommand(
      "flight", "a continuous flight (oblique strip or low orbit) for five-image bundles");
  f->add_option("--frames", flight.frames, "number of images")->capture_default_str();
  f->add_option("--width", flight.width, "image width, pixels")->capture_default_str();
  f->add_option("--height", flight.height, "image height, pixels")->capture_default_str();
  f->add_option("--hfov", flight.hfov_deg, "horizontal field of view, degrees")
      ->capture_default_str();
  f->add_option("--altitude", flight.altitude_m, "camera height above ground, metres")
      ->capture_default_str();
  f->add_option("--off-nadir", flight.off_nadir_deg, "tilt from straight down, degrees (strip)")
      ->capture_default_str();
  f->add_option("--speed", flight.speed_m_per_frame, "baseline between consecutive frames, metres")
      ->capture_default_str();
  f->add_option("--heading", flight.heading_deg,
                "flight direction (strip) / start angle (orbit), degrees")
      ->capture_default_str();
  f->add_option("--look-offset", flight.look_offset_deg,
                "strip: view azimuth relative to the heading, degrees")
      ->capture_default_str();
  f->add_flag("--orbit", flight.orbit,
              "orbit the building nearest the town centre instead of a strip");
  f->add_option("--orbit-radius", flight.orbit_radius_m, "orbit: horizontal radius, metres")
      ->capture_default_str();
  f->add_option("--format", *format, "frame files: png (lossless) or jpg (as camera footage)")
      ->check(CLI::IsMember({"png", "jpg"}))
      ->capture_default_str();
  f->add_option("--jpeg-quality", flight.format.jpeg_quality, "--format jpg: quality [1, 100]")
      ->capture_default_str();
  f->add_option("--changes", flight.changes_seed,
                "render the town edited with this seed (demolished, new, raised / lowered "
                "buildings) and write the original as the city model in DIR/city_model/ "
                "(city.obj, city.gml, transform.json, changes_gt.json); 0 = no edit")
      ->capture_default_str();
  TownChangeOptions& ch = flight.changes;
  f->add_option("--changes-demolished", ch.demolished_share, "share of seen buildings demolished")
      ->capture_default_str();
  f->add_option("--changes-height", ch.height_changed_share,
                "share of seen buildings raised or lowered")
      ->capture_default_str();
  f->add_option("--changes-min-dh", ch.min_abs_dh_m, "smallest |height change|, metres")
      ->capture_default_str();
  f->add_option("--changes-max-dh", ch.max_abs_dh_m, "largest |height change|, metres")
      ->capture_default_str();
  f->add_option("--changes-new", ch.new_buildings, "new buildings added in view")
      ->capture_default_str();
  f->add_flag("--changes-lod1", ch.lod1, "write the model as LoD1 prisms (mid-roof height)");
  f->add_option("--registration-error", ch.registration_error_m,
                "error of the written transform: translation, metres")
      ->capture_default_str();
  f->add_option("--registration-error-deg", ch.registration_error_deg,
                "error of the written transform: rotation, degrees")
      ->capture_default_str();
  AddTown(f, &flight.town);
  AddRender(f, &flight.render, no_shadows);
  return f;
}

// `synth dataset`: detector training data.
CLI::App* AddDataset(CLI::App* app, DatasetOptions* options, bool* no_shadows) {
  DatasetOptions& dataset = *options;
  CLI::App* d = app->add_subcommand(
      "dataset", "detector training data: DIR/train and DIR/val with disjoint scene seeds");
  d->add_option("--train", dataset.train, "training images")->capture_default_str();
  d->add_option("--val", dataset.val, "validation images")->capture_default_str();
  d->add_option("--width", dataset.width, "image width, pixels")->capture_default_str();
  d->add_option("--height", dataset.height, "image height, pixels")->capture_default_str();
  d->add_option("--images-per-scene", dataset.images_per_scene, "images per town")
      ->capture_default_str();
  d->add_option("--min-distance", dataset.min_distance_m, "metres")->capture_default_str();
  d->add_option("--max-distance", dataset.max_distance_m, "metres")->capture_default_str();
  d->add_option("--max-off-nadir", dataset.max_off_nadir_deg, "degrees")->capture_default_str();
  AddTown(d, &dataset.town);
  AddRender(d, &dataset.render, no_shadows);
  return d;
}

}  // namespace

int RunSynthCommand(int argc, char** argv) {
  CLI::App app(
      "Synthetic oblique aerial scenes with exact ground truth (depth, masks, COCO boxes).",
      "skysweep synth");
  app.require_subcommand(1);
  SynthRequest r;
  std::string flight_format = "png";
  CLI::App* v = AddViews(&app, &r.views, &r.no_shadows);
  CLI::App* f = AddFlight(&app, &r.flight, &flight_format, &r.no_shadows);
  CLI::App* d = AddDataset(&app, &r.dataset, &r.no_shadows);
  const std::pair<CLI::App*, bool*> modes[] = {
      {v, &r.views.previews}, {f, &r.flight.previews}, {d, &r.dataset.previews}};
  for (const auto& [c, previews] : modes) {
    c->add_flag("--previews", *previews, "also write previews/ (colourised depth, boxes overlay)");
    c->add_option("--seed", r.seed, "scene seed (same seed + options -> identical files)")
        ->capture_default_str();
    c->add_option("--out", r.out_dir, "output folder (written atomically)")->required();
    c->add_option("--options", r.options_file,
                  "JSON options (or a scene.json) to repeat a run: its values replace the flags "
                  "(give --seed too)");
  }
  if (const int code = ParseCommandLine(app, argc, argv, "synth"); code >= 0) return code;
  r.flight.format.jpeg = flight_format == "jpg";
  r.mode = v->parsed() ? SynthMode::kViews : f->parsed() ? SynthMode::kFlight : SynthMode::kDataset;
  RunSynth(r);
  std::cout << "wrote " << r.out_dir << "\n";
  return 0;
}

}  // namespace skysweep::apps
