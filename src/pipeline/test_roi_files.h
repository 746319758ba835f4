// Test helper of the pipeline tests: the ground-truth boxes of rendered frames as RoI files (what
// a perfect detector would give), DIR/<frame stem>.json per frame, ignored boxes left out.
#pragma once

#include <filesystem>
#include <vector>

#include "skysweep/io/roi_json.h"
#include "skysweep/synth/synth.h"

namespace skysweep::pipeline::test_support {

inline void WriteGroundTruthRoiFiles(const std::vector<synth::RenderedFrame>& frames,
                                     const std::filesystem::path& dir, float score = 1.0f) {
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
      list.rois.push_back(r);
    }
    WriteRoiJson((dir / (std::filesystem::path(f.name).stem().string() + ".json")).string(), list);
  }
}

}  // namespace skysweep::pipeline::test_support
