// What the city model readers share: their files read within CityModelLimits, and the one-line
// error for a count beyond its limit.
#pragma once

#include <string>

#include "skysweep/change/city_model.h"

namespace skysweep::change::internal {

// The file's bytes. InputError "<path>: city model not found" for a missing file or one that
// is not a regular file, and naming the limit and SKYSWEEP_CITY_MODEL_MAX_MB when it holds more
// than limits.max_file_bytes (checked before reading).
std::string ReadCityModelFile(const std::string& path, const CityModelLimits& limits);

// InputError "<where>: <count> <what>, more than the limit of <limit> (set <variable> to raise
// it)" when count > limit.
void CheckCityModelLimit(const std::string& where, long long count, long long limit,
                         const char* what, const char* variable);

}  // namespace skysweep::change::internal
