// Shared by the libFuzzer targets: the input as a file (the readers take paths) and the rule
// that the only acceptable failure is an InputError (a one-line message for the user). Any other
// exception escapes LLVMFuzzerTestOneInput and libFuzzer reports it as a crash.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "skysweep/core/error.h"

namespace skysweep::fuzz {

// A per-process scratch folder under $TMPDIR (several fuzzers may run at once).
inline const std::filesystem::path& ScratchDir() {
  static const std::filesystem::path dir = [] {
    const auto d =
        std::filesystem::temp_directory_path() / ("skysweep_fuzz_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

inline std::string WriteInput(const std::string& name, const std::uint8_t* data, std::size_t size) {
  const std::string path = (ScratchDir() / name).string();
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

// Runs `fn`; an InputError is the expected outcome for bad input and is swallowed.
template <typename F>
void ExpectOnlyInputErrors(F&& fn) {
  try {
    fn();
  } catch (const InputError&) {
  }
}

}  // namespace skysweep::fuzz
