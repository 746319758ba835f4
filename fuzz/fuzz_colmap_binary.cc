// COLMAP binary model (cameras.bin, images.bin, points3D.bin). The input starts with two
// little-endian uint32 lengths (of cameras.bin and images.bin, clamped to what is there); the
// rest is points3D.bin.
#include <algorithm>
#include <cstring>
#include <string>

#include "fuzz_util.h"
#include "skysweep/io/sparse_model.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace skysweep;
  if (size < 8) return 0;
  std::uint32_t len[2];
  std::memcpy(len, data, 8);
  const std::string in(reinterpret_cast<const char*>(data) + 8, size - 8);
  const auto dir = fuzz::ScratchDir() / "binary";
  std::filesystem::create_directories(dir);
  const char* names[3] = {"cameras.bin", "images.bin", "points3D.bin"};
  std::size_t pos = 0;
  for (int i = 0; i < 3; ++i) {
    const std::size_t n = i < 2 ? std::min<std::size_t>(len[i], in.size() - pos) : in.size() - pos;
    std::ofstream((dir / names[i]).string(), std::ios::binary | std::ios::trunc)
        << in.substr(pos, n);
    pos += n;
  }
  fuzz::ExpectOnlyInputErrors([&] { ReadSparseModelBinary(dir.string()); });
  return 0;
}
