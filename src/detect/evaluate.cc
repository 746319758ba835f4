// `eval-detect`: runs the detector over annotated images and reports AP50 (VOC all-point) and
// COCO AP@[.5:.95] (detection_eval.h), the PR curve as CSV and PNG, and metrics.json.
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "skysweep/core/error.h"
#include "skysweep/core/logging.h"
#include "skysweep/core/timer.h"
#include "skysweep/detect/training.h"
#include "skysweep/io/image_io.h"
#include "skysweep/io/roi_json.h"

namespace skysweep::detect {
namespace fs = std::filesystem;

namespace {

// The detections of every sample, with what scoring and writing them needs.
struct EvalDetections {
  std::vector<GroundTruthImage> gt;
  std::vector<std::vector<Roi>> dets;
  std::vector<double> scales;                    // network / image pixels, per image
  nlohmann::json all = nlohmann::json::array();  // detections.json: one RoI list per image
  double seconds = 0;                            // detection time of all the images
};

// The sample's region of its image (its crop, or all of it), checked against its annotated size.
ImageView<const std::uint8_t> SampleView(const DetectionSample& s, const ImageU8& full) {
  ImageView<const std::uint8_t> view = full.view();
  if (!s.crop.empty()) {
    SKYSWEEP_REQUIRE(s.crop.x1 <= full.width() && s.crop.y1 <= full.height())
        << s.image_path << ": region outside the image";
    view = ImageView<const std::uint8_t>(
        full.Row(s.crop.y0) + static_cast<std::ptrdiff_t>(s.crop.x0) * full.channels(),
        s.crop.width(), s.crop.height(), full.channels(), full.stride());
  }
  SKYSWEEP_REQUIRE(view.width == s.width && view.height == s.height)
      << s.image_path << ": image is " << view.width << "x" << view.height << ", annotations say "
      << s.width << "x" << s.height;
  return view;
}

EvalDetections DetectAll(const Detector& detector, const EvalDetectOptions& options) {
  EvalDetections e;
  Timer timer;
  for (std::size_t i = 0; i < options.samples.size(); ++i) {
    const DetectionSample& s = options.samples[i];
    const ImageU8 full = ReadImageRgb(s.image_path);
    const ImageView<const std::uint8_t> view = SampleView(s, full);
    e.dets.push_back(detector.Detect(view, options.detect));
    e.scales.push_back(detector.InputScale(view.width, view.height, options.detect));
    e.gt.push_back({s.boxes, s.ignore});
    RoiList list;
    list.image = fs::path(s.image_path).filename().string();
    list.width = s.width;
    list.height = s.height;
    list.rois = e.dets.back();
    e.all.push_back(nlohmann::json::parse(RoiListToJsonString(list)));
    SKYSWEEP_LOG(kDebug) << s.image_path << ": " << e.dets.back().size() << " detections";
  }
  e.seconds = timer.ElapsedSeconds();
  return e;
}

// metrics.json: AP50 and COCO AP overall, by box size and (masks) of the masks, with the model
// and the detection settings they were measured with.
nlohmann::json EvalMetrics(const EvalDetectOptions& options, const Detector& detector,
                           const DetectionEvalResult& result, const EvalDetections& e, bool masks) {
  const double seconds = e.seconds;
  nlohmann::json metrics = nlohmann::json::parse(EvalResultToJson(result));
  metrics["model"] = options.model;
  metrics["num_images"] = options.samples.size();
  metrics["seconds_per_image"] = seconds / options.samples.size();
  metrics["score_threshold"] = options.detect.score_threshold;
  metrics["scale"] = options.detect.scale;  // 0 = the model's input size
  if (options.detect.scale == 0) {          // each image resized to this long side
    metrics["input_long_side"] = options.detect.input_long_side > 0
                                     ? options.detect.input_long_side
                                     : detector.config().input_long_side;
  }
  metrics["nms"] = std::string(ToString(options.detect.nms.method));
  // AP by box size: the long side at the network input, < 32 px, 32-96 px, >= 96 px.
  const std::pair<const char*, std::array<double, 2>> buckets[] = {
      {"small", {0, 32}}, {"medium", {32, 96}}, {"large", {96, 1e9}}};
  for (const auto& [name, range] : buckets) {
    const DetectionEvalResult r =
        EvaluateDetectionsInSizeRange(e.gt, e.dets, e.scales, range[0], range[1]);
    metrics["by_size"][name] = {{"ap50", r.ap50},
                                {"ap75", r.ap75},
                                {"coco_ap", r.coco_ap},
                                {"num_ground_truth", r.num_ground_truth}};
  }
  metrics["by_size"]["side"] =
      "long side of the box at the network input: small < 32 px <= "
      "medium < 96 px <= large";
  if (masks) {
    const DetectionEvalResult segm = EvaluateMasks(e.gt, e.dets);
    metrics["segm"] = nlohmann::json::parse(EvalResultToJson(segm));
    metrics["segm"]["iou"] = "mask (outline pixels; ground truth without outline: its box)";
    SKYSWEEP_LOG(kInfo) << "mask AP50 " << segm.ap50 << "  mask COCO AP " << segm.coco_ap;
  }
  return metrics;
}

void WriteTextFile(const fs::path& p, const std::string& text) {
  WriteFileAtomically(p.string(), [&](const std::string& temp) {
    std::ofstream f(temp);
    f << text;
    SKYSWEEP_REQUIRE(f.good()) << temp << ": write failed";
  });
}

}  // namespace

DetectionEvalResult RunEvalDetect(const EvalDetectOptions& options) {
  SKYSWEEP_REQUIRE_FIELD(!options.samples.empty(), "samples") << "is empty: no images to evaluate";
  SKYSWEEP_REQUIRE_FIELD(!options.out_dir.empty(), "out_dir") << "must be set";
  const std::unique_ptr<Detector> detector = Detector::Load(options.model);
  const EvalDetections e = DetectAll(*detector, options);
  const double seconds = e.seconds;
  DetectionEvalResult result = EvaluateDetections(e.gt, e.dets);
  const bool masks = detector->has_masks() && options.detect.masks;
  EnsureDirectory(options.out_dir);
  const fs::path out(options.out_dir);
  const nlohmann::json metrics = EvalMetrics(options, *detector, result, e, masks);
  WriteTextFile(out / "metrics.json", metrics.dump(2) + "\n");
  WriteTextFile(out / "pr_curve.csv", PrCurveToCsv(result.pr50));
  WriteTextFile(out / "detections.json", e.all.dump(1) + "\n");
  const ImageU8 plot = DrawPrCurve(result.pr50, options.title, result.ap50);
  WriteImage((out / "pr_curve.png").string(), plot.view());
  SKYSWEEP_LOG(kInfo) << "AP50 " << result.ap50 << "  COCO AP " << result.coco_ap << "  ("
                      << result.num_ground_truth << " boxes, " << options.samples.size()
                      << " images, " << seconds / options.samples.size() << " s/image)";
  return result;
}

}  // namespace skysweep::detect
