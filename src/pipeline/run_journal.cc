#include "run_journal.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <set>
#include <sstream>

#include "skysweep/core/error.h"
#include "skysweep/io/image_io.h"

namespace skysweep::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kStateDir = ".skysweep";
// Options that change how a run works, not what it writes.
const std::set<std::string> kOptionsThatDoNotMatter = {"decode_ahead_frames", "background_writes"};

// NaN and infinities are written as null by nlohmann::json.
double Number(const json& j) {
  return j.is_null() ? std::numeric_limits<double>::quiet_NaN() : j.get<double>();
}

std::string FolderOf(const std::string& out_dir, const std::string& key_frame_name) {
  return (fs::path(out_dir) / fs::path(key_frame_name).stem()).string();
}

// Regular files of `folder` and their sizes, by name.
json FolderFiles(const std::string& folder) {
  json files = json::object();
  for (const auto& e : fs::directory_iterator(folder)) {
    if (e.is_regular_file()) files[e.path().filename().string()] = e.file_size();
  }
  return files;
}

bool FolderHolds(const std::string& folder, const json& files) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) return false;
  for (const auto& [name, size] : files.items()) {
    const fs::path p = fs::path(folder) / name;
    if (!fs::is_regular_file(p, ec) || fs::file_size(p, ec) != size.get<std::uintmax_t>()) {
      return false;
    }
  }
  return true;
}

// The first option (dotted path) whose value differs, "" when none.
std::string FirstDifference(const json& now, const json& then, const std::string& prefix,
                            std::string* values) {
  std::set<std::string> keys;
  for (const auto& [k, v] : now.items()) keys.insert(k);
  for (const auto& [k, v] : then.items()) keys.insert(k);
  for (const std::string& k : keys) {
    if (prefix.empty() && kOptionsThatDoNotMatter.count(k)) continue;
    const json a = now.contains(k) ? now.at(k) : json();
    const json b = then.contains(k) ? then.at(k) : json();
    if (a.is_object() && b.is_object()) {
      const std::string d = FirstDifference(a, b, prefix + k + ".", values);
      if (!d.empty()) return d;
    } else if (a != b) {
      *values = "is " + a.dump() + " but was " + b.dump() + " in the interrupted run";
      return prefix + k;
    }
  }
  return "";
}

void AppendDurably(const std::string& path, const std::string& line) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0644);
  SKYSWEEP_REQUIRE(fd >= 0) << path << ": cannot write (" << std::strerror(errno) << ")";
  std::size_t done = 0;
  int error = 0;
  while (done < line.size()) {
    const ssize_t n = ::write(fd, line.data() + done, line.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      error = n < 0 ? errno : EIO;
      break;
    }
    done += static_cast<std::size_t>(n);
  }
  if (error == 0 && ::fsync(fd) != 0) error = errno;
  ::close(fd);
  SKYSWEEP_REQUIRE(error == 0) << path << ": cannot write (" << std::strerror(error) << ")";
}

}  // namespace

json SummaryToJson(const KeyFrameSummary& k, bool with_stage_order) {
  json timings = json::object();
  for (const auto& [name, ms] : k.timings.stages) timings[name] = ms;
  json j{{"name", k.name},
         {"index", k.index},
         {"num_rois", k.num_rois},
         {"roi_area_share", k.roi_area_share},
         {"depth_range", {k.min_depth, k.max_depth}},
         {"timings_ms", timings},
         {"latency_ms", k.latency_ms},
         {"full_depth_ms", k.full_depth_ms},
         {"selective_speedup", k.speedup},
         {"agreement_within_one_plane", k.agreement},
         {"rois_with_outline", k.rois_with_outline},
         {"masked_out_pixels", k.masked_out_pixels},
         {"rois_from", k.rois_from},
         {"num_carried", k.num_carried},
         {"building_ids", k.building_ids},
         {"num_model_rois", k.num_model_rois},
         {"change_counts", k.change_counts},
         {"roi_sweeps", k.roi_sweeps}};
  if (with_stage_order) {
    json stages = json::array();
    for (const auto& [name, ms] : k.timings.stages) stages.push_back({name, ms});
    j["timings_in_order"] = stages;
  }
  return j;
}

KeyFrameSummary SummaryFromJson(const json& j, const std::string& source) {
  try {
    KeyFrameSummary k;
    k.name = j.at("name").get<std::string>();
    k.index = j.at("index").get<int>();
    k.num_rois = j.at("num_rois").get<int>();
    k.roi_area_share = Number(j.at("roi_area_share"));
    k.min_depth = Number(j.at("depth_range").at(0));
    k.max_depth = Number(j.at("depth_range").at(1));
    // In stage order when written by the journal ([name, ms] pairs), else by name.
    const json& t = j.contains("timings_in_order") ? j.at("timings_in_order") : j.at("timings_ms");
    if (t.is_array()) {
      for (const json& s : t)
        k.timings.stages.emplace_back(s.at(0).get<std::string>(), Number(s.at(1)));
    } else {
      for (const auto& [name, ms] : t.items()) k.timings.stages.emplace_back(name, Number(ms));
    }
    k.latency_ms = Number(j.at("latency_ms"));
    k.full_depth_ms = Number(j.at("full_depth_ms"));
    k.speedup = Number(j.at("selective_speedup"));
    k.agreement = Number(j.at("agreement_within_one_plane"));
    k.rois_with_outline = j.at("rois_with_outline").get<int>();
    k.masked_out_pixels = j.at("masked_out_pixels").get<long long>();
    k.rois_from = j.at("rois_from").get<std::string>();
    k.num_carried = j.at("num_carried").get<int>();
    k.building_ids = j.at("building_ids").get<std::vector<int>>();
    k.num_model_rois = j.at("num_model_rois").get<int>();
    k.change_counts = j.at("change_counts").get<std::vector<std::pair<std::string, int>>>();
    k.roi_sweeps = j.at("roi_sweeps").get<std::vector<depth::RoiSweep>>();
    return k;
  } catch (const json::exception& e) {
    SKYSWEEP_FAIL() << source << ": key-frame record: " << e.what();
  }
}

OutputLock::OutputLock(const std::string& out_dir) {
  const fs::path dir = fs::path(out_dir) / kStateDir;
  EnsureDirectory(dir.string());
  const std::string path = (dir / "lock").string();
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  SKYSWEEP_REQUIRE(fd_ >= 0) << path << ": cannot open (" << std::strerror(errno) << ")";
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int error = errno;
    char pid[32] = {};
    const ssize_t n = ::pread(fd_, pid, sizeof(pid) - 1, 0);
    ::close(fd_);
    fd_ = -1;
    SKYSWEEP_REQUIRE(error != EWOULDBLOCK)
        << out_dir << ": another skysweep run"
        << (n > 0 ? " (pid " + std::string(pid, std::strcspn(pid, "\n")) + ")" : std::string())
        << " is writing into this folder";
    SKYSWEEP_FAIL() << path << ": cannot lock (" << std::strerror(error) << ")";
  }
  const std::string me = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, me.data(), me.size(), 0) < 0) {
    // The pid only improves the other run's message; the lock holds without it.
  }
}

OutputLock::~OutputLock() {
  if (fd_ >= 0) ::close(fd_);  // releases the flock
}

void RemoveLeftoverTemporaries(const std::string& out_dir) {
  std::error_code ec;
  for (const fs::path& dir : {fs::path(out_dir), fs::path(out_dir) / kStateDir}) {
    if (!fs::is_directory(dir, ec)) continue;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
      const std::string name = e.path().filename().string();
      if (name.size() > 1 && name[0] == '.' && name.find(".tmp") != std::string::npos) {
        fs::remove_all(e.path(), ec);
      }
    }
  }
}

RunJournal::RunJournal(const std::string& out_dir, const json& options, bool resume)
    : out_dir_(out_dir), dir_((fs::path(out_dir) / kStateDir).string()) {
  EnsureDirectory(dir_);
  const std::string options_path = (fs::path(dir_) / "options.json").string();
  std::error_code ec;
  if (resume && fs::is_regular_file(options_path, ec)) {
    json recorded;
    try {
      recorded = json::parse(ReadFileToString(options_path, "run options"));
    } catch (const json::exception& e) {
      SKYSWEEP_FAIL() << options_path << ": not valid JSON (" << e.what() << ")";
    }
    std::string values;
    const std::string differs = FirstDifference(options, recorded, "", &values);
    SKYSWEEP_REQUIRE_FIELD(differs.empty(), differs) << values << ": cannot resume " << out_dir;
    ReadJournal();
    RewriteJournal();
    return;
  }
  for (const auto& e : fs::directory_iterator(dir_, ec)) {
    const std::string name = e.path().filename().string();
    if (name == "journal.jsonl" || name.rfind("state-", 0) == 0) fs::remove(e.path(), ec);
  }
  WriteBytesAtomically(options_path, options.dump(2) + "\n");
  SyncToDisk(options_path);
  SyncToDisk(dir_);
}

void RunJournal::ReadJournal() {
  const std::string path = (fs::path(dir_) / "journal.jsonl").string();
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return;
  std::istringstream lines(ReadFileToString(path, "run journal"));
  std::string line;
  // A line cut short by a kill has no newline or does not parse: it and what follows are redone.
  while (std::getline(lines, line) && !lines.eof()) {
    Entry entry;
    try {
      const json j = json::parse(line);
      entry.summary = SummaryFromJson(j.at("key_frame"), path);
      entry.state_file = j.at("state").get<std::string>();
      if (!FolderHolds(FolderOf(out_dir_, entry.summary.name), j.at("files"))) break;
    } catch (const std::exception&) {
      break;
    }
    completed_.push_back(std::move(entry));
    journal_lines_.push_back(line);
  }
  // Only the last finished key-frame's state is kept; without it, nothing can be continued.
  while (!completed_.empty() && !completed_.back().state_file.empty() &&
         !fs::is_regular_file(fs::path(dir_) / completed_.back().state_file, ec)) {
    completed_.clear();
    journal_lines_.clear();
  }
  if (!completed_.empty()) last_state_file_ = completed_.back().state_file;
  sequence_ = static_cast<int>(completed_.size());
}

void RunJournal::RewriteJournal() const {
  std::string text;
  for (const std::string& line : journal_lines_) text += line + "\n";
  const std::string path = (fs::path(dir_) / "journal.jsonl").string();
  WriteBytesAtomically(path, text);
  SyncToDisk(path);
  SyncToDisk(dir_);
}

std::string RunJournal::LastState() const {
  if (last_state_file_.empty()) return "";
  return ReadFileToString((fs::path(dir_) / last_state_file_).string(), "run state");
}

void RunJournal::Record(const KeyFrameSummary& k, const std::string& folder,
                        const std::string& state) {
  // The folder (its files, its entries, its name in OUT) and the state file on the disk first, in
  // one flush of the file system that holds them; then the line that names them.
  const json files = FolderFiles(folder);
  std::string state_file;
  if (!state.empty()) {
    state_file = "state-" + std::to_string(++sequence_) + ".bin";
    WriteBytesAtomically((fs::path(dir_) / state_file).string(), state);
  }
  SyncFileSystemToDisk(out_dir_);
  const json line{{"key_frame", SummaryToJson(k, true)}, {"files", files}, {"state", state_file}};
  AppendDurably((fs::path(dir_) / "journal.jsonl").string(), line.dump() + "\n");
  if (!last_state_file_.empty() && last_state_file_ != state_file) {
    std::error_code ec;
    fs::remove(fs::path(dir_) / last_state_file_, ec);
  }
  last_state_file_ = state_file;
}

}  // namespace skysweep::pipeline
