// What `skysweep run --resume` reads back from OUT/.skysweep: the input is journal.jsonl, or
// options.json, a NUL byte and journal.jsonl. Without a NUL the recorded options are the run's
// own (kOptions with run id kRunId), so the journal's lines are reached. OUT holds a key-frame
// folder 000002/ with depth.pfm (4 bytes) and the state file state-1.bin ("abcd") for lines to
// name. The journal is opened for resuming as the run does, and its state read.
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "../src/pipeline/run_journal.h"
#include "fuzz_util.h"

namespace {

const char* kRunId = "00000000c0ffee00";
const char* kOptions = R"({"key_every": 1, "sparse_dir": "s", "depth": {"scale": 0.5}})";

void WriteFile(const std::filesystem::path& path, const char* data, std::size_t size) {
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(data, std::streamsize(size));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace skysweep;
  namespace fs = std::filesystem;
  static const nlohmann::json options = nlohmann::json::parse(kOptions);
  const fs::path out = fuzz::ScratchDir() / "out";
  const fs::path state = out / ".skysweep";
  fs::create_directories(out / "000002");
  fs::create_directories(state);
  WriteFile(out / "000002" / "depth.pfm", "Pf\n1", 4);
  WriteFile(state / "state-1.bin", "abcd", 4);
  const char* text = reinterpret_cast<const char*>(data);
  const char* nul = static_cast<const char*>(std::memchr(text, '\0', size));
  if (nul == nullptr) {
    nlohmann::json recorded = options;
    recorded["run_id"] = kRunId;
    const std::string o = recorded.dump();
    WriteFile(state / "options.json", o.data(), o.size());
    WriteFile(state / "journal.jsonl", text, size);
  } else {
    WriteFile(state / "options.json", text, std::size_t(nul - text));
    WriteFile(state / "journal.jsonl", nul + 1, size - std::size_t(nul - text) - 1);
  }
  fuzz::ExpectOnlyInputErrors([&] {
    pipeline::RunJournal journal(out.string(), options, /*resume=*/true);
    if (!journal.completed().empty() && !journal.completed().back().state_file.empty() &&
        journal.LastState() != "abcd") {
      __builtin_trap();  // a state that is not the file the last line names
    }
  });
  return 0;
}
