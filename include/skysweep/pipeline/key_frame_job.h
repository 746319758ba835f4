// One key-frame of `skysweep run` (pipeline.h) as a unit of work, so the key-frames of a sequence
// can run in any order on several processes or machines (the Python package's Dask runner).
// KeyFrameJob::Run writes OUT/<frame>/ with the same bytes RunPipeline writes (the same code
// runs; results do not depend on the thread count or on which key-frames ran before), and
// WriteRunFiles assembles summary.json and report.html as RunPipeline does at its end.
// Detector output can depend on LibTorch's thread count: for byte-identical RoIs give the same
// num_threads as the reference run, or use full / rois_dir.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "skysweep/pipeline/pipeline.h"

namespace skysweep::pipeline {

class KeyFrameRunner;

struct KeyFrameTask {
  std::string name;                  // reference image name (as in the sparse model)
  int index = 0;                     // its position in the sequence (name order)
  std::array<std::string, 4> views;  // ref-2, ref-1, ref+1, ref+2
  std::string out_subdir;  // the key-frame's folder under out_dir (name without extension)
};

class KeyFrameJob {
 public:
  // Validates the options (InputError with RunOptions::Validate()'s line; follow must be kOff),
  // reads the sparse model and loads the detector unless options.full or options.rois_dir. The
  // detector is shared by every job of the process with the same model, threshold, scale and
  // thread count, so it is loaded once per process.
  explicit KeyFrameJob(const RunOptions& options);
  ~KeyFrameJob();
  KeyFrameJob(const KeyFrameJob&) = delete;
  KeyFrameJob& operator=(const KeyFrameJob&) = delete;

  const RunOptions& options() const { return options_; }
  // Frames of the sequence (the model's images in name order).
  int num_frames() const;
  // The key-frames RunPipeline processes, in its order.
  std::vector<KeyFrameTask> Plan() const;
  // Processes the key-frame whose reference is frame `index` of the sequence (InputError when it
  // lacks two neighbours on either side) and writes out_dir/<frame>/ atomically (a temporary
  // sibling folder renamed when complete). Not thread-safe: one Run at a time per job.
  KeyFrameSummary Run(int index);
  // Writes out_dir/summary.json and (options.write_report) out_dir/report.html for the given
  // key-frames, whose folders must exist; total_s is the run's wall time.
  void WriteRunFiles(const std::vector<KeyFrameSummary>& key_frames, double total_s);

 private:
  RunOptions options_;
  std::unique_ptr<KeyFrameRunner> runner_;
};

// A key-frame's summary as JSON (the summary.json entry plus the per-stage timings in order),
// to move results between processes; FromJson(ToJson(k)) == k.
std::string KeyFrameSummaryToJson(const KeyFrameSummary& k);
KeyFrameSummary KeyFrameSummaryFromJson(const std::string& text);

}  // namespace skysweep::pipeline
