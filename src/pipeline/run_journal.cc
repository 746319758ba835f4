#include "run_journal.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <random>
#include <set>
#include <sstream>
#include <string_view>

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

// A name the run gives the files it writes into a folder: no path, no "." or "..".
bool PlainFileName(const std::string& name) {
  return !name.empty() && name != "." && name != ".." && name.find('/') == std::string::npos &&
         name.find('\0') == std::string::npos;
}

// A state file name the journal writes: state-<n>.bin.
bool StateFileName(const std::string& name) {
  const std::string_view s(name);
  if (s.size() <= 10 || s.substr(0, 6) != "state-" || s.substr(s.size() - 4) != ".bin")
    return false;
  const std::string_view digits = s.substr(6, s.size() - 10);
  return digits.size() <= 9 &&
         std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; });
}

std::uint32_t Crc32(std::string_view bytes) {
  return static_cast<std::uint32_t>(
      crc32_z(crc32_z(0, nullptr, 0), reinterpret_cast<const Bytef*>(bytes.data()), bytes.size()));
}

// 16 hex digits from the system's entropy.
std::string NewRunId() {
  std::random_device entropy;
  const std::uint64_t id = (std::uint64_t{entropy()} << 32) ^ entropy();
  char text[17];
  std::snprintf(text, sizeof(text), "%016llx", static_cast<unsigned long long>(id));
  return text;
}

bool FolderHolds(const std::string& folder, const json& files) {
  std::error_code ec;
  if (!files.is_object() || !fs::is_directory(folder, ec)) return false;
  for (const auto& [name, size] : files.items()) {
    if (!PlainFileName(name)) return false;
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
         {"matched_whole_image", k.matched_whole_image},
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
    k.matched_whole_image = j.value("matched_whole_image", false);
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
    SKYSWEEP_REQUIRE(recorded.is_object()) << options_path << ": not a JSON object";
    if (const auto id = recorded.find("run_id"); id != recorded.end()) {
      SKYSWEEP_REQUIRE(id->is_string()) << options_path << ": run_id must be a string";
      run_id_ = id->get<std::string>();
      recorded.erase(id);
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
  run_id_ = NewRunId();
  json recorded = options;
  recorded["run_id"] = run_id_;
  WriteBytesAtomically(options_path, recorded.dump(2) + "\n");
  SyncToDisk(options_path);
  SyncToDisk(dir_);
}

void RunJournal::ReadJournal() {
  const std::string path = (fs::path(dir_) / "journal.jsonl").string();
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return;
  std::istringstream lines(ReadFileToString(path, "run journal"));
  std::string line;
  // A line cut short by a kill has no newline or does not parse: it and what follows are redone,
  // as from a line of another run, one out of sequence order or one whose folder changed.
  while (std::getline(lines, line) && !lines.eof()) {
    Entry entry;
    try {
      const json j = json::parse(line);
      if (j.at("run").get<std::string>() != run_id_) break;
      entry.summary = SummaryFromJson(j.at("key_frame"), path);
      if (!completed_.empty() && entry.summary.index <= completed_.back().summary.index) break;
      entry.state_file = j.at("state").get<std::string>();
      if (!entry.state_file.empty()) {
        if (!StateFileName(entry.state_file)) break;
        entry.state_size = j.at("state_size").get<std::uint64_t>();
        entry.state_crc32 = j.at("state_crc32").get<std::uint32_t>();
      }
      if (!FolderHolds(FolderOf(out_dir_, entry.summary.name), j.at("files"))) break;
    } catch (const std::exception&) {
      break;
    }
    completed_.push_back(std::move(entry));
    journal_lines_.push_back(line);
  }
  // Only the last finished key-frame's state is kept; without it intact, nothing can be
  // continued.
  if (!completed_.empty() && !completed_.back().state_file.empty()) {
    const Entry& last = completed_.back();
    const fs::path state = fs::path(dir_) / last.state_file;
    std::string bytes;
    if (fs::is_regular_file(state, ec) && fs::file_size(state, ec) == last.state_size) {
      bytes = ReadFileToString(state.string(), "run state");
    }
    if (bytes.size() == last.state_size && Crc32(bytes) == last.state_crc32) {
      last_state_ = std::move(bytes);
    } else {
      completed_.clear();
      journal_lines_.clear();
    }
  }
  if (!completed_.empty()) last_state_file_ = completed_.back().state_file;
  sequence_ = static_cast<int>(completed_.size());
}

void RunJournal::Restart() {
  completed_.clear();
  journal_lines_.clear();
  last_state_.clear();
  RewriteJournal();
}

void RunJournal::RewriteJournal() const {
  std::string text;
  for (const std::string& line : journal_lines_) text += line + "\n";
  const std::string path = (fs::path(dir_) / "journal.jsonl").string();
  WriteBytesAtomically(path, text);
  SyncToDisk(path);
  SyncToDisk(dir_);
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
  json line{{"run", run_id_},
            {"key_frame", SummaryToJson(k, true)},
            {"files", files},
            {"state", state_file}};
  if (!state_file.empty()) {
    line["state_size"] = state.size();
    line["state_crc32"] = Crc32(state);
  }
  AppendDurably((fs::path(dir_) / "journal.jsonl").string(), line.dump() + "\n");
  if (!last_state_file_.empty() && last_state_file_ != state_file) {
    std::error_code ec;
    fs::remove(fs::path(dir_) / last_state_file_, ec);
  }
  last_state_file_ = state_file;
}

}  // namespace skysweep::pipeline
