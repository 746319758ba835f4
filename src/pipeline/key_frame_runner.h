// The pipeline's key-frame runner behind KeyFrameJob (key_frame_job.h): RunPipeline's own code
// for one key-frame and for the run files, so both paths write the same bytes.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "roi_source.h"
#include "skysweep/pipeline/pipeline.h"

namespace skysweep::pipeline {

class KeyFrameRunner {
 public:
  virtual ~KeyFrameRunner() = default;
  virtual std::vector<std::string> SequenceNames() const = 0;
  virtual KeyFrameSummary RunKeyFrame(int reference_index) = 0;
  virtual void WriteRunFiles(const std::vector<KeyFrameSummary>& key_frames, double total_s) = 0;
};

// Validates `options` (InputError). `roi_source` null: created from the options as RunPipeline
// does (unused with options.full).
std::unique_ptr<KeyFrameRunner> MakeKeyFrameRunner(const RunOptions& options,
                                                   std::shared_ptr<RoiSource> roi_source);

}  // namespace skysweep::pipeline
