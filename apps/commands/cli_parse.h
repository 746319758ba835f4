// Shared argument parsing of the subcommands: help goes to stdout (exit 0), a bad argument gives
// one line "skysweep <command>: error: ... (see --help)" on stderr and exit code 2.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <iostream>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "skysweep/core/error.h"
#include "skysweep/depth/depth_options.h"

namespace skysweep::apps {

// Returns -1 when the command should go on, otherwise the exit code.
inline int ParseCommandLine(CLI::App& app, int argc, char** argv, const char* command) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e, std::cout, std::cerr);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e, std::cout, std::cerr);
  } catch (const CLI::ParseError& e) {
    std::cerr << "skysweep " << command << ": error: " << e.what() << " (see --help)\n";
    return 2;
  }
  return -1;
}

// The depth-engine flags shared by `depth` and `run`: --scale, --planes, --depth-range, --p1,
// --p2, --no-lsd, --no-refine, --no-per-roi-planes, --matching-upsampling, --bilinear-sampling,
// --threads. Bind them with AddDepthFlags, then Apply() after
// parsing. The depth range and thread count go to the caller's own fields (the commands keep them
// outside DepthOptions).
struct DepthFlags {
  std::string quality;  // a DepthQuality name; empty = the defaults
  CLI::Option* planes_option = nullptr;
  CLI::Option* upsampling_option = nullptr;
  CLI::Option* bilinear_option = nullptr;
  int planes = 0;
  std::vector<double> depth_range;  // MIN, MAX; empty = from the sparse points
  bool no_lsd = false;
  bool no_refine = false;
  bool no_per_roi_planes = false;

  // Sets the fronto-parallel plane set, LSD and refinement of `options`, and min / max depth
  // when --depth-range was given.
  // With --quality, the preset's fields that no flag of their own set come from the preset.
  void Apply(depth::DepthOptions* options, double* min_depth, double* max_depth) const {
    int total_planes = planes;
    if (!quality.empty()) {
      depth::DepthOptions preset = *options;
      depth::ApplyQuality(*depth::DepthQualityFromString(quality), &preset);
      if (planes_option->count() == 0) total_planes = preset.TotalPlanes();
      if (upsampling_option->count() == 0) {
        options->matching_upsampling = preset.matching_upsampling;
      }
      if (bilinear_option->count() == 0) options->bilinear_sampling = preset.bilinear_sampling;
    }
    options->plane_sets = {depth::PlaneSet{{0, 0, -1}, total_planes}};
    options->lsd_adaptive_p2 = !no_lsd;
    options->refine = !no_refine;
    options->per_roi_planes = !no_per_roi_planes;
    if (!depth_range.empty()) {
      *min_depth = depth_range[0];
      *max_depth = depth_range[1];
    }
  }
};

inline void AddDepthFlags(CLI::App& app, depth::DepthOptions* options, int* num_threads,
                          DepthFlags* flags) {
  flags->planes = options->TotalPlanes();
  app.add_option("--scale", options->scale, "depth processing scale (0, 1] (the paper: 0.5)")
      ->capture_default_str();
  app.add_option("--quality", flags->quality,
                 "depth preset: fast (64 planes), balanced (the defaults) or accurate (2x "
                 "matching upsampling and bilinear sampling: sub-pixel, ~2x the time); flags "
                 "given with it override its fields")
      ->check(CLI::IsMember({"fast", "balanced", "accurate"}));
  flags->planes_option =
      app.add_option("--planes", flags->planes, "number of fronto-parallel planes")
          ->capture_default_str();
  app.add_option("--depth-range", flags->depth_range,
                 "MIN,MAX z-depth in metres (default: percentiles of the sparse points)")
      ->delimiter(',')
      ->expected(2);
  app.add_option("--p1", options->p1, "SGM penalty P1 (Census bits per view)")
      ->capture_default_str();
  app.add_option("--p2", options->p2, "SGM penalty P2 (Census bits per view)")
      ->capture_default_str();
  app.add_flag("--no-lsd", flags->no_lsd, "constant P2 (no LSD-adaptive P2)");
  app.add_flag("--no-refine", flags->no_refine, "no sub-plane refinement (the paper's WTA)");
  app.add_flag("--no-per-roi-planes", flags->no_per_roi_planes,
               "every RoI sweeps the image's depth range (default: each RoI its own, from the "
               "sparse points inside its box)");
  app.add_flag("--roi-fine-step", options->roi_fine_step,
               "a RoI's own range is swept with all planes, a finer step (default: the image's "
               "planes inside it, the image's step)");
  flags->upsampling_option =
      app.add_option("--matching-upsampling", options->matching_upsampling,
                     "1 or 2: upsample the matching images 2x before their Census (half-pixel "
                     "sampling, more accurate depth, ~1.6x time)")
          ->capture_default_str();
  flags->bilinear_option = app.add_flag("--bilinear-sampling", options->bilinear_sampling,
                                        "interpolate the view costs bilinearly between pixels");
  app.add_flag("--coarse-to-fine,!--exact-sweep", options->coarse_to_fine,
               "sweep all planes at half resolution, then only a band of planes per pixel at "
               "full resolution (the default: ~1.6x faster at 960x540, 128 planes); "
               "--exact-sweep matches every plane at full resolution (docs/depth.md)");
  app.add_option("--band-planes", options->band_planes,
                 "--coarse-to-fine: narrowest band (a multiple of 16)")
      ->capture_default_str();
  app.add_option("--max-band-planes", options->max_band_planes,
                 "--coarse-to-fine: widest band, at depth edges")
      ->capture_default_str();
  app.add_option("--ambiguous-band-planes", options->ambiguous_band_planes,
                 "--coarse-to-fine: band where the coarse cost is ambiguous")
      ->capture_default_str();
  app.add_option("--threads", *num_threads, "worker threads (0 = all cores)")
      ->capture_default_str();
}

// A command's flags by the option field each sets, as the library names the field in
// InputError::field() (core/error.h): nested fields with their parent, e.g. "depth.scale".
using FieldFlags = std::map<std::string, std::string, std::less<>>;

// The line a command shows for `e`: the flag of its field followed by its detail; the library's
// message when the error names no field or the field has no flag.
inline std::string MessageWithFlag(const InputError& e, const FieldFlags& flags) {
  const auto it = flags.find(e.field());
  if (e.field().empty() || it == flags.end()) return e.what();
  return it->second + " " + std::string(e.detail());
}

// Runs `body`, rethrowing its InputError as MessageWithFlag shows it.
template <typename F>
auto WithFlagNames(const FieldFlags& flags, F&& body) {
  try {
    return body();
  } catch (const InputError& e) {
    throw InputError(MessageWithFlag(e, flags));
  }
}

// The flags of DepthFlags / AddDepthFlags by the fields of the commands' options (`depth` the
// DepthOptions, min_depth / max_depth / num_threads the command's own). Flags that invert their
// field (--no-lsd) have no entry: the library's "refine is false" reads right only as a field.
inline const FieldFlags& DepthFieldFlags() {
  static const FieldFlags kFlags = {
      {"min_depth", "--depth-range MIN"},
      {"max_depth", "--depth-range MAX"},
      {"num_threads", "--threads"},
      {"depth.num_threads", "--threads"},
      {"depth.scale", "--scale"},
      {"depth.p1", "--p1"},
      {"depth.p2", "--p2"},
      {"depth.plane_sets[0].num_planes", "--planes"},
      {"depth.matching_upsampling", "--matching-upsampling"},
      {"depth.bilinear_sampling", "--bilinear-sampling"},
      {"depth.coarse_to_fine", "--coarse-to-fine"},
      {"depth.band_planes", "--band-planes"},
      {"depth.max_band_planes", "--max-band-planes"},
      {"depth.ambiguous_band_planes", "--ambiguous-band-planes"},
  };
  return kFlags;
}

// DepthFieldFlags() and a command's own `flags`.
inline FieldFlags WithDepthFieldFlags(FieldFlags flags) {
  flags.insert(DepthFieldFlags().begin(), DepthFieldFlags().end());
  return flags;
}

}  // namespace skysweep::apps
