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
  DirectoryFeed(std::string dir, const DirectoryFeedOptions& options)
      : dir_(std::move(dir)), options_(options) {}

  std::optional<std::string> Next(const std::atomic<bool>* stop) override {
    Timer idle;
    for (;;) {
      if (stop && stop->load()) return std::nullopt;
      const std::map<std::string, std::uintmax_t> waiting = Poll();
      if (!waiting.empty()) {
        SkipBacklog(waiting);
        const auto first = waiting.upper_bound(last_);
        if (first != waiting.end()) {
          const auto& [name, size] = *first;
          // A later frame exists: the camera has finished this one. The newest must keep its
          // size over two polls (it may still be written).
          const bool later = std::next(first) != waiting.end();
          const auto seen = sizes_.find(name);
          if (size > 0 && (later || (seen != sizes_.end() && seen->second == size))) {
            Take(name, size);
            return name;
          }
        }
        sizes_ = waiting;
      }
      if (idle.ElapsedSeconds() > options_.idle_timeout_s) return std::nullopt;
      std::this_thread::sleep_for(std::chrono::duration<double>(options_.poll_s));
    }
  }

 private:
  // Image files after the last emitted name, with their sizes; files at or before it are
  // checked by ReportNotTaken (a frame cannot go back in the sequence).
  std::map<std::string, std::uintmax_t> Poll() {
    std::map<std::string, std::uintmax_t> waiting;
    std::set<std::string> old;
    std::error_code ec;
    for (fs::directory_iterator it(dir_, ec), end; !ec && it != end; it.increment(ec)) {
      if (!IsImageFile(it->path()) || !it->is_regular_file(ec)) continue;
      const std::string name = it->path().filename().string();
      if (!last_.empty() && name <= last_) {
        ReportNotTaken(name);
        old.insert(name);
      } else {
        waiting[name] = it->file_size(ec);
      }
    }
    // What is remembered is what the folder holds now: memory follows the folder, not the run.
    old_names_ = std::move(old);
    for (auto it = reported_.begin(); it != reported_.end();) {
      it = old_names_.count(*it) ? std::next(it) : reported_.erase(it);
    }
    return waiting;
  }

  // Online runs that fall behind: beyond max_backlog finished frames waiting, the oldest are
  // skipped (reported through on_skip) so that the run stays at most max_backlog frames late.
  void SkipBacklog(const std::map<std::string, std::uintmax_t>& waiting) {
    if (options_.max_backlog <= 0) return;
    // The newest may still be written; the others are finished frames that wait.
    const int finished = static_cast<int>(waiting.size()) - 1;
    const int skip = finished - options_.max_backlog;
    if (skip <= 0) return;
    const std::string reason = std::to_string(finished) +
                               " frames were waiting, more than max_backlog " +
                               std::to_string(options_.max_backlog) + "; skipped to keep up";
    auto it = waiting.begin();
    for (int i = 0; i < skip; ++i, ++it) {
      if (options_.on_skip) options_.on_skip(it->first, reason);
      Take(it->first, it->second);
    }
  }

  void Take(const std::string& name, std::uintmax_t size) {
    last_ = name;
    old_names_.insert(name);
    recent_.emplace_back(name, size);
    if (recent_.size() > kRecent) recent_.erase(recent_.begin());
    sizes_.clear();
  }

  // Each once: a frame that arrives after later ones (it was not in the folder before), or one
  // of the last taken frames rewritten after it was taken.
  void ReportNotTaken(const std::string& name) {
    if (reported_.count(name)) return;
    const std::string path = (fs::path(dir_) / name).string();
    for (const auto& [taken, size] : recent_) {
      if (taken != name) continue;
      std::error_code ec;
      if (fs::file_size(path, ec) == size || ec) return;  // the frame already emitted
      reported_.insert(name);
      SKYSWEEP_LOG(kWarning) << "skipping frame " << name << ": " << path
                             << " was rewritten after it was taken; the new version is ignored";
      return;
    }
    if (old_names_.count(name)) return;  // listed before: taken, skipped or reported
    reported_.insert(name);
    SKYSWEEP_LOG(kWarning) << "skipping frame " << name << ": " << path
                           << " arrived after later frames";
  }

  static constexpr std::size_t kRecent = 8;  // taken frames watched for rewrites
  std::string dir_;
  DirectoryFeedOptions options_;
  std::string last_;
  std::map<std::string, std::uintmax_t> sizes_;  // sizes at the previous poll
  std::set<std::string> old_names_;  // files at or before last_ at the last poll, and the taken
  std::vector<std::pair<std::string, std::uintmax_t>> recent_;  // the last taken, their sizes
  std::set<std::string> reported_;  // names reported by ReportNotTaken, still in the folder
};

}  // namespace

std::unique_ptr<FrameFeed> MakeSequenceFeed(std::vector<std::string> names) {
  return std::make_unique<SequenceFeed>(std::move(names));
}
std::unique_ptr<FrameFeed> MakeStreamFeed(std::istream& in) {
  return std::make_unique<StreamFeed>(in);
}
std::unique_ptr<FrameFeed> MakeDirectoryFeed(std::string dir, const DirectoryFeedOptions& options) {
  return std::make_unique<DirectoryFeed>(std::move(dir), options);
}

}  // namespace skysweep::pipeline
