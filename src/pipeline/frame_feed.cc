#include "frame_feed.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>
#include <set>
#include <thread>

#include "skysweep/core/logging.h"
#include "skysweep/core/timer.h"

namespace skysweep::pipeline {
namespace {

namespace fs = std::filesystem;

class SequenceFeed final : public FrameFeed {
 public:
  explicit SequenceFeed(std::vector<std::string> names) : names_(std::move(names)) {}
  std::optional<std::string> Next(const std::atomic<bool>* stop) override {
    if ((stop && stop->load()) || next_ >= names_.size()) return std::nullopt;
    return names_[next_++];
  }

 private:
  std::vector<std::string> names_;
  std::size_t next_ = 0;
};

class StreamFeed final : public FrameFeed {
 public:
  explicit StreamFeed(std::istream& in) : in_(in) {}
  std::optional<std::string> Next(const std::atomic<bool>* stop) override {
    std::string line;
    while (!(stop && stop->load()) && std::getline(in_, line)) {
      const auto b = line.find_first_not_of(" \t\r");
      if (b == std::string::npos || line[b] == '#') continue;
      const auto e = line.find_last_not_of(" \t\r");
      return line.substr(b, e - b + 1);
    }
    return std::nullopt;
  }

 private:
  std::istream& in_;
};

bool IsImageFile(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".tif" || ext == ".tiff" ||
         ext == ".ppm";
}

class DirectoryFeed final : public FrameFeed {
 public:
  DirectoryFeed(std::string dir, double poll_s, double idle_timeout_s)
      : dir_(std::move(dir)), poll_s_(poll_s), idle_timeout_s_(idle_timeout_s) {}

  std::optional<std::string> Next(const std::atomic<bool>* stop) override {
    Timer idle;
    for (;;) {
      if (stop && stop->load()) return std::nullopt;
      // Candidates: names after the last emitted one, with their current sizes.
      std::map<std::string, std::uintmax_t> now;
      std::error_code ec;
      for (fs::directory_iterator it(dir_, ec), end; !ec && it != end; it.increment(ec)) {
        if (!it->is_regular_file(ec) || !IsImageFile(it->path())) continue;
        const std::string name = it->path().filename().string();
        const std::uintmax_t size = it->file_size(ec);
        if (!last_.empty() && name <= last_) {
          ReportNotTaken(name, size);
          continue;
        }
        now[name] = size;
      }
      if (!now.empty()) {
        const auto& [name, size] = *now.begin();
        const auto seen = sizes_.find(name);
        if (seen != sizes_.end() && seen->second == size && size > 0) {
          last_ = name;
          taken_[name] = size;
          sizes_.clear();
          return name;
        }
        sizes_ = now;
      }
      if (idle.ElapsedSeconds() > idle_timeout_s_) return std::nullopt;
      std::this_thread::sleep_for(std::chrono::duration<double>(poll_s_));
    }
  }

 private:
  // A frame cannot go back in the sequence: files at or before the last emitted name are not
  // taken. Each is reported once: rewritten after it was taken, or arrived after later frames.
  void ReportNotTaken(const std::string& name, std::uintmax_t size) {
    const auto taken = taken_.find(name);
    if (taken != taken_.end() && taken->second == size) return;  // the frame already emitted
    if (!reported_.insert(name).second) return;
    const std::string path = (fs::path(dir_) / name).string();
    if (taken != taken_.end()) {
      SKYSWEEP_LOG(kWarning) << "skipping frame " << name << ": " << path
                             << " was rewritten after it was taken; the new version is ignored";
    } else {
      SKYSWEEP_LOG(kWarning) << "skipping frame " << name << ": " << path
                             << " arrived after later frames";
    }
  }

  std::string dir_;
  double poll_s_, idle_timeout_s_;
  std::string last_;
  std::map<std::string, std::uintmax_t> sizes_;  // sizes at the previous poll
  std::map<std::string, std::uintmax_t> taken_;  // emitted names and their sizes then
  std::set<std::string> reported_;               // names reported by ReportNotTaken
};

}  // namespace

std::unique_ptr<FrameFeed> MakeSequenceFeed(std::vector<std::string> names) {
  return std::make_unique<SequenceFeed>(std::move(names));
}
std::unique_ptr<FrameFeed> MakeStreamFeed(std::istream& in) {
  return std::make_unique<StreamFeed>(in);
}
std::unique_ptr<FrameFeed> MakeDirectoryFeed(std::string dir, double poll_s,
                                             double idle_timeout_s) {
  return std::make_unique<DirectoryFeed>(std::move(dir), poll_s, idle_timeout_s);
}

}  // namespace skysweep::pipeline
