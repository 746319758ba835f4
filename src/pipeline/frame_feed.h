// Sources of frame names for the pipeline: a fixed sequence, standard input, or a growing folder.
#pragma once

#include <atomic>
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
// New image files in `dir` (png, jpg, jpeg, tif, tiff, ppm), in name order, each emitted once
// its size has stayed the same over two polls (so half-written files are not read). Files whose
// names sort before the last emitted one, or that are rewritten after they were emitted, are
// ignored with one warning each. Ends after `idle_timeout_s` without news.
std::unique_ptr<FrameFeed> MakeDirectoryFeed(std::string dir, double poll_s, double idle_timeout_s);

}  // namespace skysweep::pipeline
