// What lets `skysweep run --resume` continue an interrupted run, in OUT/.skysweep/:
//   options.json   the options that decide the outputs, recorded when the run starts
//   journal.jsonl  one line per finished key-frame, appended and synced after its folder is in
//                  place and synced: its summary, the sizes of its files, its state file
//   state-<n>.bin  what the run carries to the next key-frame (RoI tracker, change fusion) after
//                  the journal's last key-frame (core/state_bytes.h)
//   lock           flock()ed by the run writing into OUT (released by the kernel when it dies)
// A key-frame counts as finished only when its journal line is complete and its folder still
// holds the recorded files at their recorded sizes; a resumed run keeps the finished key-frames
// in sequence order up to the first that is not, and computes the rest.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "skysweep/pipeline/pipeline.h"

namespace skysweep::pipeline {

// A key-frame's summary.json entry; with_stage_order adds "timings_in_order" ([stage, ms] pairs:
// the object "timings_ms" is ordered by name), so that SummaryFromJson(SummaryToJson(k)) == k.
nlohmann::json SummaryToJson(const KeyFrameSummary& k, bool with_stage_order = false);
// Throws InputError naming `source` when a field is missing or of the wrong type.
KeyFrameSummary SummaryFromJson(const nlohmann::json& j, const std::string& source);

// One writer per output folder: holds OUT/.skysweep/lock while it lives. Throws InputError
// "OUT: another skysweep run (pid N) is writing into this folder" when a live process holds it.
class OutputLock {
 public:
  explicit OutputLock(const std::string& out_dir);
  ~OutputLock();
  OutputLock(const OutputLock&) = delete;
  OutputLock& operator=(const OutputLock&) = delete;

 private:
  int fd_ = -1;
};

// Removes what a killed writer left in `out_dir`: temporary key-frame folders and files
// (".<name>.tmp..."). Only while holding the folder's OutputLock.
void RemoveLeftoverTemporaries(const std::string& out_dir);

class RunJournal {
 public:
  struct Entry {
    KeyFrameSummary summary;
    std::string state_file;  // file name in OUT/.skysweep, "" = nothing carried
  };

  // resume: `options` must equal the recorded ones (InputError naming the first option that
  // differs; decode_ahead_frames and background_writes do not matter), and the finished
  // key-frames become completed(); without a record the run starts from the beginning. Without
  // resume any earlier record is discarded and `options` recorded.
  RunJournal(const std::string& out_dir, const nlohmann::json& options, bool resume);

  const std::vector<Entry>& completed() const { return completed_; }
  // The state after the last completed key-frame ("" when none or nothing was carried).
  std::string LastState() const;
  // After key-frame `k`'s folder is in place: makes `state` (may be empty) and a journal line
  // naming the folder's files durable, then drops the previous state file.
  void Record(const KeyFrameSummary& k, const std::string& folder, const std::string& state);

 private:
  void ReadJournal();
  void RewriteJournal() const;

  std::string out_dir_, dir_;
  std::vector<Entry> completed_;
  std::vector<std::string> journal_lines_;  // of completed_
  std::string last_state_file_;
  int sequence_ = 0;  // numbers the state files
};

}  // namespace skysweep::pipeline
