// What lets `skysweep run --resume` continue an interrupted run, in OUT/.skysweep/:
//   options.json   the options that decide the outputs, recorded when the run starts, and the
//                  run's id ("run_id", random, drawn then)
//   journal.jsonl  one line per finished key-frame, appended and synced after its folder is in
//                  place and synced: the run's id, its summary, the sizes of its files, its state
//                  file with that file's size and CRC-32
//   state-<n>.bin  what the run carries to the next key-frame (RoI tracker, change fusion) after
//                  the journal's last key-frame (core/state_bytes.h)
//   lock           flock()ed by the run writing into OUT (released by the kernel when it dies)
// A key-frame counts as finished only when its journal line is complete, names this run, comes
// after the line before it in the sequence, and its folder still holds the recorded files at
// their recorded sizes; a resumed run keeps the finished key-frames in sequence order up to the
// first that is not, and computes the rest. Only the last finished key-frame's state is kept:
// when it is missing or differs from its recorded size and CRC-32, every key-frame is computed
// again (a run whose key-frames carry nothing resumes after the last finished one).
#pragma once

#include <cstdint>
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
    std::string state_file;  // file name in OUT/.skysweep (state-<n>.bin), "" = nothing carried
    std::uint64_t state_size = 0;
    std::uint32_t state_crc32 = 0;
  };

  // resume: `options` must equal the recorded ones (InputError naming the first option that
  // differs; decode_ahead_frames and background_writes do not matter), and the finished
  // key-frames become completed(); without a record the run starts from the beginning. Without
  // resume any earlier record is discarded and `options` recorded.
  RunJournal(const std::string& out_dir, const nlohmann::json& options, bool resume);

  const std::vector<Entry>& completed() const { return completed_; }
  // The state after the last completed key-frame ("" when none or nothing was carried), as read
  // and checked against its size and CRC-32 when the journal was opened.
  const std::string& LastState() const { return last_state_; }
  // Forgets the completed key-frames (a state that the journal's checks passed but its reader
  // refused): the run computes every key-frame again.
  void Restart();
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
  std::string last_state_;
  std::string run_id_;  // of the run that writes the journal (options.json "run_id")
  int sequence_ = 0;    // numbers the state files
};

}  // namespace skysweep::pipeline
