#include "key_frame_writer.h"

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "json_file.h"
#include "mask_filter.h"
#include "roi_source.h"
#include "skysweep/core/error.h"
#include "skysweep/core/timer.h"
#include "skysweep/io/depth_io.h"
#include "skysweep/io/image_io.h"
#include "skysweep/io/point_cloud.h"
#include "skysweep/io/roi_json.h"
#include "skysweep/io/roi_mask.h"

namespace skysweep::pipeline {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// rois.json of a key-frame: the RoI list (io/roi_json.h, readable by --rois-dir) with, per box,
// the sweep it was matched with ("depth_sweep": range, planes, steps; depth::RoiSweep).
void WriteKeyFrameRoiJson(const std::string& path, const RoiList& list,
                          const std::vector<depth::RoiSweep>& sweeps) {
  ValidateRois(list.rois, list.width, list.height, path);
  json j = json::parse(RoiListToJsonString(list));
  if (sweeps.size() == list.rois.size()) {
    for (std::size_t i = 0; i < sweeps.size(); ++i) j["rois"][i]["depth_sweep"] = sweeps[i];
  }
  WriteBytesAtomically(path, j.dump(2) + '\n');
}

// A JPEG of `image` kThumbnailWidth px wide (area resize) for the report.
void WriteThumbnail(const std::string& path, const ImageU8& image) {
  const int w = std::min(kThumbnailWidth, image.width());
  const int h =
      std::max(1, static_cast<int>(std::lround(image.height() * double(w) / image.width())));
  ImageWriteOptions jpeg;
  jpeg.jpeg_quality = 85;
  WriteImage(path, ResizeImageArea(image.view(), w, h).view(), jpeg);
}

}  // namespace

std::string FrameStem(const std::string& name) { return fs::path(name).stem().string(); }

void WriteKeyFrameFolder(const ComputedKeyFrame& job, const KeyFrameWriteOptions& options,
                         const change::CityModel* city, KeyFrameSummary* k) {
  // Into a temporary folder, renamed when complete.
  Timer write_timer;
  const Frame& ref = job.reference;
  const KeyFrameOutputs& want = options.outputs;
  const std::string stem = FrameStem(ref.name);
  const fs::path final_dir = fs::path(options.out_dir) / stem;
  const fs::path tmp_dir =
      fs::path(options.out_dir) / ("." + stem + ".tmp-" + std::to_string(::getpid()));
  std::error_code ec;
  fs::remove_all(tmp_dir, ec);
  EnsureDirectory(tmp_dir.string());
  // Each output's time (drawing and encoding included) as "write.<file>".
  auto timed = [&](const std::string& file, const auto& write) {
    Timer t;
    write();
    k->timings.Add("write." + file, t.ElapsedMs());
  };
  // A picture: its file when chosen, its thumbnail for the report (ReportFrameFromFolder).
  auto picture = [&](const char* file, const char* thumb, bool write_full, const auto& draw) {
    timed(write_full ? file : thumb, [&] {
      const ImageU8 image = draw();
      if (write_full) WriteImage((tmp_dir / file).string(), image.view());
      if (options.thumbnails) WriteThumbnail((tmp_dir / thumb).string(), image);
    });
  };
  try {
    RoiList list;
    list.image = ref.name;
    list.width = ref.stored_width;
    list.height = ref.stored_height;
    list.rois = job.rois;
    timed("rois.json", [&] {
      WriteKeyFrameRoiJson((tmp_dir / "rois.json").string(), list, job.result.roi_sweeps);
    });
    const std::vector<Roi> image_rois = RoisResized(job.rois, ref.stored_width, ref.stored_height,
                                                    ref.image.width(), ref.image.height());
    if (AnyOutline(image_rois)) {
      // Building masks: 16-bit labels, k = the k-th box of rois.json, 0 = background.
      timed("mask.png", [&] {
        WriteImage16((tmp_dir / "mask.png").string(),
                     RasterizeOutlines(image_rois, ref.image.width(), ref.image.height()).view());
      });
    }
    if (want.overlay || options.thumbnails) {
      picture("detections.png", "thumb_detections.jpg", want.overlay,
              [&] { return DrawRoiOverlay(ref.image.view(), image_rois); });
    }
    if (want.depth) {
      timed("depth.pfm",
            [&] { WritePfm((tmp_dir / "depth.pfm").string(), job.result.depth.view()); });
    }
    if (want.confidence) {
      timed("confidence.pfm",
            [&] { WritePfm((tmp_dir / "confidence.pfm").string(), job.result.confidence.view()); });
    }
    // One colour range for the selective and the full map so they can be compared.
    DepthColorRange range;
    range.min_depth = k->min_depth;
    range.max_depth = k->max_depth;
    if (want.png || options.thumbnails) {
      picture("depth.png", "thumb_depth.jpg", want.png,
              [&] { return ColorizeDepth(job.result.depth.view(), range); });
    }
    if (want.ply) {
      timed("points.ply", [&] {
        WriteDepthPly((tmp_dir / "points.ply").string(), job.result.depth.view(), job.result.camera,
                      ref.image.view());
      });
    }
    if (!job.full.depth.empty()) {
      if (want.depth) {
        timed("depth_full.pfm",
              [&] { WritePfm((tmp_dir / "depth_full.pfm").string(), job.full.depth.view()); });
      }
      if (want.png || options.thumbnails) {
        picture("depth_full.png", "thumb_depth_full.jpg", want.png,
                [&] { return ColorizeDepth(job.full.depth.view(), range); });
      }
    }
    if (job.model_view) {
      WriteJsonFile((tmp_dir / "change.json").string(),
                    change::KeyFrameChangeToJson(*city, job.change));
      picture("change.png", "thumb_change.jpg", true, [&] {
        return change::DrawChangeOverlay(ref.image.view(), *job.model_view, job.change,
                                         job.measurement);
      });
    }
    fs::remove_all(final_dir, ec);
    fs::rename(tmp_dir, final_dir, ec);
    SKYSWEEP_REQUIRE(!ec) << final_dir.string() << ": cannot move the key-frame folder into place ("
                          << ec.message() << ")";
  } catch (...) {
    fs::remove_all(tmp_dir, ec);
    throw;
  }
  k->timings.Add("write", write_timer.ElapsedMs());
}

}  // namespace skysweep::pipeline
