// JSON files of the pipeline's outputs, written atomically (io/image_io.h WriteFileAtomically)
// with a stream check, one space of indent.
#pragma once

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "skysweep/core/error.h"
#include "skysweep/io/image_io.h"

namespace skysweep::pipeline {

inline void WriteJsonFile(const std::string& path, const nlohmann::json& j, int indent = 1) {
  WriteFileAtomically(path, [&](const std::string& tmp) {
    std::ofstream out(tmp);
    out << j.dump(indent) << '\n';
    out.close();
    SKYSWEEP_REQUIRE(out.good()) << "cannot write " << path;
  });
}

}  // namespace skysweep::pipeline
