// JSON files of the pipeline's outputs, written atomically (io/image_io.h WriteBytesAtomically:
// a failed write names the file and the reason), one space of indent.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "skysweep/core/error.h"
#include "skysweep/io/image_io.h"

namespace skysweep::pipeline {

inline void WriteJsonFile(const std::string& path, const nlohmann::json& j, int indent = 1) {
  WriteBytesAtomically(path, j.dump(indent) + '\n');
}

}  // namespace skysweep::pipeline
