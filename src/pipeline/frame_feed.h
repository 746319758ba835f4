// Sources of frame names for the pipeline: a fixed sequence, standard input, or a growing folder.
#pragma once

#include <atomic>
#include <functional>
#include <istream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace skysweep::pipeline {

class FrameFeed {
 public:
  virtual ~FrameFeed() = default;
  // The next frame's image name, or nullopt at the end (or when *stop became true).
  virtual std::optional<std::string> Next(const std::atomic<bool>* stop) = 0;
};

// The names in the given order.
std::unique_ptr<FrameFeed> MakeSequenceFeed(std::vector<std::string> names);
// One name per line (blank lines and lines starting with '#' skipped) until EOF.
std::unique_ptr<FrameFeed> MakeStreamFeed(std::istream& in);
struct DirectoryFeedOptions {
  double poll_s = 0.25;          // polling interval, s
  double idle_timeout_s = 30.0;  // the feed ends after this long without a new frame, s
  // > 0: when more than this many finished frames wait, the oldest are skipped (on_skip is told
  // each name and why) so the run stays at most max_backlog frames behind the camera. 0 = every
  // frame is taken, however late.
  int max_backlog = 0;
  std::function<void(const std::string& name, const std::string& reason)> on_skip;
};
// New image files in `dir` (png, jpg, jpeg, tif, tiff, ppm), in name order. A file is emitted at
// once when a later one exists (the camera has moved on), the newest only once its size has
// stayed the same over two polls (so a half-written file is not read). Files whose names sort
// before the last emitted one, or one of the last frames rewritten after it was emitted, are
// ignored with one warning each. What the feed remembers is bounded by the folder's files.
std::unique_ptr<FrameFeed> MakeDirectoryFeed(std::string dir, const DirectoryFeedOptions& options);

}  // namespace skysweep::pipeline
