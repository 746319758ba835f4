// COLMAP text model (cameras.txt, images.txt, points3D.txt). The input holds the three files
// separated by NUL bytes (text files contain none); missing parts are empty files.
#include <string>

#include "fuzz_util.h"
#include "skysweep/io/sparse_model.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace skysweep;
  const std::string in(reinterpret_cast<const char*>(data), size);
  const auto dir = fuzz::ScratchDir() / "text";
  std::filesystem::create_directories(dir);
  const char* names[3] = {"cameras.txt", "images.txt", "points3D.txt"};
  std::size_t pos = 0;
  for (int i = 0; i < 3; ++i) {
    const std::size_t end = i < 2 ? std::min(in.find('\0', pos), in.size()) : in.size();
    std::ofstream((dir / names[i]).string(), std::ios::binary | std::ios::trunc)
        << in.substr(std::min(pos, in.size()), end - std::min(pos, in.size()));
    pos = end + 1;
  }
  fuzz::ExpectOnlyInputErrors([&] { ReadSparseModelText(dir.string()); });
  return 0;
}
