// Test helpers of the pipeline tests: a rendered flight written to disk, the ground-truth boxes
// of rendered frames as RoI files (what a perfect detector would give), DIR/<frame stem>.json per
// frame, ignored boxes left out; with `outlines`, each box carries its building's visible pixels as
// outline (a perfect mask head); and the run options over both.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "skysweep/io/roi_json.h"
#include "skysweep/io/roi_mask.h"
#include "skysweep/pipeline/pipeline.h"
#include "skysweep/synth/synth.h"

namespace skysweep::pipeline::test_support {

// A rendered flight written as a synth folder at `dir` (images, sparse model, ground truth);
// returns its frames.
inline std::vector<synth::RenderedFrame> WriteTestFlight(const synth::FlightOptions& options,
                                                         std::uint64_t seed,
                                                         const std::filesystem::path& dir) {
  std::vector<synth::RenderedFrame> frames = synth::RenderFlight(options, seed);
  synth::SceneInfo info;
  info.mode = "flight";
  info.seeds = {seed};
  synth::WriteSynthFolder(frames, info, dir.string());
  return frames;
}

inline void WriteGroundTruthRoiFiles(const std::vector<synth::RenderedFrame>& frames,
                                     const std::filesystem::path& dir, float score = 1.0f,
                                     bool outlines = false) {
  std::filesystem::create_directories(dir);
  for (const auto& f : frames) {
    RoiList list;
    list.image = f.name;
    list.width = f.image.width();
    list.height = f.image.height();
    for (const auto& b : f.boxes) {
      if (b.ignore) continue;
      Roi r;
      r.x0 = b.x0;
      r.y0 = b.y0;
      r.x1 = b.x1;
      r.y1 = b.y1;
      r.score = score;
      if (outlines) {
        ImageU8 mask(b.x1 - b.x0, b.y1 - b.y0, 1);
        for (int y = b.y0; y < b.y1; ++y)
          for (int x = b.x0; x < b.x1; ++x)
            mask(x - b.x0, y - b.y0) = f.instance_mask(x, y) == b.instance;
        r.outline = TraceOutline(
            mask.view(), MaskGrid{static_cast<double>(b.x0), static_cast<double>(b.y0)}, 0.0);
      }
      list.rois.push_back(r);
    }
    WriteRoiJson((dir / (std::filesystem::path(f.name).stem().string() + ".json")).string(), list);
  }
}

// Run options over a test folder `root` holding the flight of WriteTestFlight in root/flight and
// its RoI files in root/rois; outputs go to root/<out>.
inline RunOptions FlightRunOptions(const std::filesystem::path& root, const std::string& out) {
  RunOptions o;
  o.sparse_dir = (root / "flight" / "sparse").string();
  o.images_dir = (root / "flight" / "images").string();
  o.out_dir = (root / out).string();
  o.rois_dir = (root / "rois").string();
  return o;
}

}  // namespace skysweep::pipeline::test_support
