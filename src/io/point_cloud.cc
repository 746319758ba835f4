// Binary little-endian PLY point clouds from a depth map: each valid pixel centre back-projected
// at its z-depth with the depth map's camera, coloured from the reference image.
#include "skysweep/io/point_cloud.h"

#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <opencv2/imgproc.hpp>

#include "opencv_image.h"
#include "skysweep/core/error.h"
#include "skysweep/io/image_io.h"

namespace skysweep {

long long WriteDepthPly(const std::string& path, ImageView<const float> depth, const Camera& camera,
                        ImageView<const std::uint8_t> image) {
  static_assert(std::endian::native == std::endian::little,
                "PLY writer assumes a little-endian host");
  SKYSWEEP_REQUIRE(!depth.empty() && depth.channels == 1)
      << path << ": depth map is empty or has more than one channel";
  SKYSWEEP_REQUIRE(camera.width() == depth.width && camera.height() == depth.height)
      << path << ": camera is " << camera.width() << "x" << camera.height()
      << " but the depth map is " << depth.width << "x" << depth.height;
  ImageU8 resized;
  if (!image.empty()) {
    SKYSWEEP_REQUIRE(image.channels == 1 || image.channels == 3)
        << path << ": colour image must be gray or RGB, has " << image.channels << " channels";
    if (image.width != depth.width || image.height != depth.height) {
      cv::Mat dst;
      cv::resize(AsMat(image), dst, cv::Size(depth.width, depth.height), 0, 0, cv::INTER_AREA);
      resized = ImageFromMatU8(dst);
      image = resized.view();
    }
  }
  long long count = 0;
  for (int y = 0; y < depth.height; ++y) {
    for (int x = 0; x < depth.width; ++x) {
      const float d = depth(x, y);
      if (std::isfinite(d) && d > 0) ++count;
    }
  }
  WriteStreamAtomically(path, [&](std::ostream& out) {
    out << "ply\nformat binary_little_endian 1.0\ncomment skysweep depth point cloud\n"
        << "element vertex " << count << "\n"
        << "property float x\nproperty float y\nproperty float z\n"
        << "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
    char record[15];
    for (int y = 0; y < depth.height; ++y) {
      for (int x = 0; x < depth.width; ++x) {
        const float d = depth(x, y);
        if (!(std::isfinite(d) && d > 0)) continue;
        const Vector3d X = camera.BackProject(Vector2d(x + 0.5, y + 0.5), d);
        const float xyz[3] = {static_cast<float>(X.x()), static_cast<float>(X.y()),
                              static_cast<float>(X.z())};
        std::memcpy(record, xyz, 12);
        std::uint8_t rgb[3] = {255, 255, 255};
        if (!image.empty()) {
          if (image.channels == 3) {
            rgb[0] = image(x, y, 0);
            rgb[1] = image(x, y, 1);
            rgb[2] = image(x, y, 2);
          } else {
            rgb[0] = rgb[1] = rgb[2] = image(x, y);
          }
        }
        std::memcpy(record + 12, rgb, 3);
        out.write(record, sizeof(record));
      }
    }
  });
  return count;
}

}  // namespace skysweep
