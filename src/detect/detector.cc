// Public detector API: configuration (JSON), model files, torchvision checkpoint import and
// inference with scaling, tiling and Soft-NMS (Bodla et al. 2017) post-processing.
// Model file = one torch::serialize archive: every parameter and buffer by name + "config_json".
#include "skysweep/detect/detector.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>

#include "detector_impl.h"
#include "faster_rcnn.h"
#include "model_archive.h"
#include "skysweep/core/error.h"
#include "skysweep/core/logging.h"
#include "skysweep/io/image_io.h"
#include "skysweep/io/roi_mask.h"

namespace skysweep::detect {

// ---- Detector -----------------------------------------------------------------------------------
Detector::Detector(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Detector::~Detector() = default;
const DetectorConfig& Detector::config() const { return impl_->config; }

std::unique_ptr<Detector> Detector::Create(const DetectorConfig& config, unsigned seed) {
  torch::manual_seed(seed);
  auto impl = std::make_unique<Impl>(config);
  impl->net->eval();
  return std::unique_ptr<Detector>(new Detector(std::move(impl)));
}

Detector::Impl::Impl(const DetectorConfig& c) : config(c), net(FasterRcnn(c)) {}

void SaveNet(FasterRcnnImpl& net, const DetectorConfig& config, const std::string& path,
             bool float16) {
  torch::serialize::OutputArchive archive;
  archive.write("config_json", c10::IValue(config.ToJson()));
  archive.write("skysweep_model_version", c10::IValue(static_cast<int64_t>(1)));
  for (const auto& p : net.named_parameters()) {
    const torch::Tensor t = p.value().detach();
    archive.write("p." + p.key(), float16 ? t.to(torch::kHalf) : t.clone());
  }
  for (const auto& b : net.named_buffers()) {
    const torch::Tensor t = b.value().detach();
    const bool is_float = t.scalar_type() == torch::kFloat;
    archive.write("b." + b.key(), float16 && is_float ? t.to(torch::kHalf) : t.clone());
  }
  WriteFileAtomically(path, [&](const std::string& temp) { archive.save_to(temp); });
}

namespace {

// Where LoadWeights finds the file's tensors: false when the file has no value `key`.
using TensorLookup = std::function<bool(const std::string& key, torch::Tensor* t)>;

// The file's tensor `t` for the network's `target` (`kind` "tensor" or "buffer"): it stays inside
// its stored data, has the target's shape, a dtype that converts to the target's without loss of
// meaning (float16 or float32 for floating-point targets, one of them for the whole file) and, for
// floating point, only finite values. Returns it converted to the target's dtype.
torch::Tensor CheckedWeight(const torch::Tensor& t, const torch::Tensor& target, const char* kind,
                            const std::string& name, const std::string& path,
                            c10::optional<c10::ScalarType>* float_dtype) {
  SKYSWEEP_REQUIRE(TensorFitsItsStorage(t))
      << path << ": " << kind << " " << name << " reaches past its stored data";
  SKYSWEEP_REQUIRE(t.sizes() == target.sizes())
      << path << ": " << kind << " " << name << " has shape " << t.sizes() << ", expected "
      << target.sizes();
  const c10::ScalarType dtype = t.scalar_type();
  if (!target.is_floating_point()) {
    SKYSWEEP_REQUIRE(dtype == target.scalar_type())
        << path << ": " << kind << " " << name << " has dtype " << dtype << ", expected "
        << target.scalar_type();
    return t.clone();
  }
  SKYSWEEP_REQUIRE(dtype == torch::kHalf || dtype == torch::kFloat)
      << path << ": " << kind << " " << name << " has dtype " << dtype
      << ", expected Half or Float";
  if (!float_dtype->has_value()) *float_dtype = dtype;
  SKYSWEEP_REQUIRE(dtype == **float_dtype) << path << ": " << kind << " " << name << " is " << dtype
                                           << " but the weights before it are " << **float_dtype;
  torch::Tensor value = t.to(target.scalar_type());
  SKYSWEEP_REQUIRE(torch::isfinite(value).all().item<bool>())
      << path << ": " << kind << " " << name << " contains non-finite values (NaN or infinity)";
  return value;
}

void LoadWeights(FasterRcnnImpl& net, const TensorLookup& get, const std::string& path,
                 const std::string& may_be_missing) {
  torch::NoGradGuard no_grad;
  const auto optional = [&](const std::string& key) {
    return !may_be_missing.empty() && key.rfind(may_be_missing, 0) == 0;
  };
  const auto hint = [&](const std::string& key) -> std::string {
    return key.rfind("mask_head.", 0) == 0 ? " (config_json has mask_head true)" : "";
  };
  c10::optional<c10::ScalarType> float_dtype;
  for (auto& p : net.named_parameters()) {
    torch::Tensor t;
    if (!get("p." + p.key(), &t) && optional(p.key())) continue;
    SKYSWEEP_REQUIRE(t.defined()) << path << ": missing tensor " << p.key() << hint(p.key());
    p.value().copy_(CheckedWeight(t, p.value(), "tensor", p.key(), path, &float_dtype));
  }
  for (auto& b : net.named_buffers()) {
    torch::Tensor t;
    if (!get("b." + b.key(), &t) && optional(b.key())) continue;
    SKYSWEEP_REQUIRE(t.defined()) << path << ": missing buffer " << b.key() << hint(b.key());
    b.value().copy_(CheckedWeight(t, b.value(), "buffer", b.key(), path, &float_dtype));
  }
}

using ArchiveValues = std::map<std::string, c10::IValue>;

bool StartsWith(const std::string& s, std::string_view prefix) {
  return s.compare(0, prefix.size(), prefix) == 0;
}

// Before the network is built: the config fields that size its layers against the shapes of the
// file's tensors, so a config_json that disagrees with the weights is refused naming the field,
// and a corrupted one cannot make the network larger than the weights in the file (whose tensors
// ReadArchiveValues checked against the bytes behind them).
void CheckConfigMatchesWeights(const DetectorConfig& c, const ArchiveValues& values,
                               const std::string& path) {
  const auto require = [&](const std::string& field, int64_t value, const char* key, int64_t d) {
    const auto it = values.find(std::string("p.") + key);
    SKYSWEEP_REQUIRE(it != values.end()) << path << ": missing tensor " << key;
    SKYSWEEP_REQUIRE(it->second.isTensor()) << path << ": p." << key << " is not a tensor";
    const torch::Tensor& t = it->second.toTensor();
    SKYSWEEP_REQUIRE(t.dim() > d) << path << ": config_json field " << field << " but tensor "
                                  << key << " has shape " << t.sizes();
    SKYSWEEP_REQUIRE(t.size(d) == value)
        << path << ": config_json field " << field << " but the weights have " << t.size(d)
        << " (tensor " << key << " dimension " << d << ")";
  };
  const bool pyramid = c.backbone == BackboneType::kMobileNetV3Large075;
  const char* marker = pyramid                                 ? "backbone.stem.weight"
                       : c.backbone == BackboneType::kResNet18 ? "backbone.conv1.weight"
                                                               : "backbone.features.0.weight";
  SKYSWEEP_REQUIRE(values.count(std::string("p.") + marker))
      << path << ": config_json field backbone is " << ToString(c.backbone)
      << " but the file holds no " << ToString(c.backbone) << " weights (no tensor " << marker
      << ")";
  const int channels = pyramid ? c.fpn_channels : c.backbone == BackboneType::kVgg16 ? 512 : 256;
  if (pyramid) {
    const std::string field = "fpn_channels is " + std::to_string(c.fpn_channels);
    require(field, c.fpn_channels, "fpn.lateral0.weight", 0);
    require(field, c.fpn_channels, "rpn_conv.weight", 0);
  }
  const int anchors = c.anchors.NumAnchorsPerCell();
  require("anchors gives " + std::to_string(anchors) + " anchors per cell (" +
              std::to_string(c.anchors.scales.size()) + " scales x " +
              std::to_string(c.anchors.ratios.size()) + " ratios)",
          anchors, "rpn_cls.weight", 0);
  if (c.backbone != BackboneType::kResNet18) {
    const int inputs = channels * c.pool_size * c.pool_size;
    require("pool_size is " + std::to_string(c.pool_size) + " (" + std::to_string(inputs) +
                " box-head inputs)",
            inputs, "roi_head.classifier.0.weight", 1);
    const bool vgg = c.backbone == BackboneType::kVgg16;
    const int dim = vgg ? c.vgg_fc_dim : c.box_head_dim;
    require(std::string(vgg ? "vgg_fc_dim" : "box_head_dim") + " is " + std::to_string(dim), dim,
            "cls_score.weight", 1);
  }
  const auto mask = std::find_if(values.begin(), values.end(),
                                 [](const auto& v) { return StartsWith(v.first, "p.mask_head."); });
  SKYSWEEP_REQUIRE(c.mask_head || mask == values.end())
      << path << ": config_json field mask_head is false but the file holds mask-head weights "
      << "(tensor " << mask->first.substr(2) << ")";
  SKYSWEEP_REQUIRE(!c.mask_head || mask != values.end())
      << path << ": config_json field mask_head is true but the file holds no mask-head weights";
}

DetectorConfig ConfigFromValues(const ArchiveValues& values, const std::string& path) {
  const auto config = values.find("config_json");
  SKYSWEEP_REQUIRE(config != values.end() && config->second.isString())
      << path << ": not a skysweep detector model (no config_json)";
  const auto version = values.find("skysweep_model_version");
  if (version != values.end()) {
    SKYSWEEP_REQUIRE(version->second.isInt() && version->second.toInt() == 1)
        << path << ": model format version "
        << (version->second.isInt() ? std::to_string(version->second.toInt()) : "?")
        << ", this build reads version 1";
  }
  return DetectorConfig::FromJson(config->second.toStringRef(), path + ":config_json");
}

// Every "p." / "b." value of the file is a parameter / buffer of `net`.
void CheckNoExtraTensors(FasterRcnnImpl& net, const ArchiveValues& values,
                         const std::string& path) {
  std::set<std::string> expected;
  for (const auto& p : net.named_parameters()) expected.insert("p." + p.key());
  for (const auto& b : net.named_buffers()) expected.insert("b." + b.key());
  for (const auto& [key, value] : values) {
    SKYSWEEP_REQUIRE(!(StartsWith(key, "p.") || StartsWith(key, "b.")) || expected.count(key))
        << path << ": tensor " << FirstLine(key.substr(2))
        << " is not part of the network config_json describes";
  }
}

// `message` on one printable line, naming `path`.
std::string OneLineNaming(const std::string& path, std::string_view message) {
  const std::string line = PrintableLine(message);
  return line.find(PrintableLine(path)) == std::string::npos ? PrintableLine(path) + ": " + line
                                                             : line;
}

}  // namespace

void LoadNetWeights(FasterRcnnImpl& net, torch::serialize::InputArchive& archive,
                    const std::string& path, const std::string& may_be_missing) {
  try {
    LoadWeights(
        net, [&](const std::string& key, torch::Tensor* t) { return archive.try_read(key, *t); },
        path, may_be_missing);
  } catch (const c10::Error& e) {
    SKYSWEEP_FAIL() << path << ": unreadable weights (" << FirstLine(e.what_without_backtrace())
                    << ")";
  }
}

DetectorConfig ReadConfigFromArchive(torch::serialize::InputArchive& archive,
                                     const std::string& path) {
  c10::IValue config_json;
  SKYSWEEP_REQUIRE(archive.try_read("config_json", config_json) && config_json.isString())
      << path << ": not a skysweep detector model (no config_json)";
  return DetectorConfig::FromJson(config_json.toStringRef(), path + ":config_json");
}

void OpenModelArchive(const std::string& path, torch::serialize::InputArchive* archive) {
  CheckArchiveFile(path);
  try {
    archive->load_from(path);
  } catch (const c10::Error& e) {
    SKYSWEEP_FAIL() << path << ": not a LibTorch archive (" << FirstLine(e.what_without_backtrace())
                    << ")";
  } catch (const std::bad_alloc&) {
    SKYSWEEP_FAIL() << path << ": out of memory while reading the archive";
  }
}

std::unique_ptr<Detector> Detector::Load(const std::string& path) {
  try {
    const ArchiveValues values = ReadArchiveValues(path);
    const DetectorConfig config = ConfigFromValues(values, path);
    CheckConfigMatchesWeights(config, values, path);
    auto impl = std::make_unique<Impl>(config);
    LoadWeights(
        *impl->net,
        [&](const std::string& key, torch::Tensor* t) {
          const auto it = values.find(key);
          if (it == values.end()) return false;
          SKYSWEEP_REQUIRE(it->second.isTensor()) << path << ": " << key << " is not a tensor";
          *t = it->second.toTensor();
          return true;
        },
        path, "");
    CheckNoExtraTensors(*impl->net, values, path);
    // Inference: the folded backbone scales multiplied into the weights once (the same products
    // forward() would form on every call).
    if (impl->net->mobilenet()) impl->net->mobilenet()->MultiplyScalesIntoWeights();
    impl->net->eval();
    return std::unique_ptr<Detector>(new Detector(std::move(impl)));
  } catch (const InputError& e) {
    throw InputError(OneLineNaming(path, e.what()));
  } catch (const InternalError&) {
    throw;  // a bug, whatever the file holds: not the file's fault
  } catch (const c10::Error& e) {
    throw InputError(OneLineNaming(path, FirstLine(e.what_without_backtrace())));
  } catch (const std::exception& e) {
    throw InputError(OneLineNaming(path, FirstLine(e.what())));
  }
}

void Detector::Save(const std::string& path, bool float16) const {
  SaveNet(*impl_->net, impl_->config, path, float16);
}

double Detector::InputScale(int width, int height, const DetectOptions& options) const {
  if (options.scale > 0) return options.scale;
  const int long_side = std::max(width, height);
  const int input =
      options.input_long_side > 0 ? options.input_long_side : impl_->config.input_long_side;
  if (input <= 0 || long_side <= 0) return 1.0;
  return static_cast<double>(input) / long_side;
}

namespace {
ImageU8 Resize(ImageView<const std::uint8_t> image, double scale, int* out_w, int* out_h) {
  const int w = std::max(1, static_cast<int>(std::lround(image.width * scale)));
  const int h = std::max(1, static_cast<int>(std::lround(image.height * scale)));
  *out_w = w;
  *out_h = h;
  ImageU8 out(w, h, image.channels);
  const int type = image.channels == 3 ? CV_8UC3 : CV_8UC1;
  const cv::Mat src(image.height, image.width, type, const_cast<std::uint8_t*>(image.data),
                    image.stride);
  cv::Mat dst(h, w, type, out.data(), out.stride());
  cv::resize(src, dst, dst.size(), 0, 0, scale < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
  return out;
}

std::vector<int> TileStarts(int size, int tile, int overlap) {
  if (size <= tile) return {0};
  std::vector<int> s;
  const int step = tile - overlap;
  for (int x = 0;; x += step) {
    if (x + tile >= size) {
      s.push_back(size - tile);
      break;
    }
    s.push_back(x);
  }
  return s;
}
}  // namespace

std::vector<Roi> Detector::Impl::DetectRaw(ImageView<const std::uint8_t> image, float min_score,
                                           int max_proposals, FeatureMaps* features) const {
  const torch::Tensor x = ImageToTensor(image, config);
  const auto [boxes, scores] = net->ForwardTest(x, min_score, max_proposals, features);
  std::vector<Roi> out(boxes.size(0));
  const auto b = boxes.accessor<float, 2>();
  const auto s = scores.accessor<float, 1>();
  for (int64_t i = 0; i < boxes.size(0); ++i)
    out[i] = Roi{b[i][0], b[i][1], b[i][2], b[i][3], s[i], "building"};
  return out;
}

namespace {

// One network input (the scaled image or a tile of it): its place in the scaled image and, when
// masks are wanted, its feature maps.
struct Tile {
  int x0 = 0, y0 = 0, width = 0, height = 0;
  FeatureMaps features;
};

// The tiles of a w x h scaled image under `options` (one when not tiling).
std::vector<Tile> Tiles(int w, int h, const DetectOptions& options) {
  if (options.tile_width == 0 || (w <= options.tile_width && h <= options.tile_height))
    return {Tile{0, 0, w, h, {}}};
  const int tw = std::min(options.tile_width, w), th = std::min(options.tile_height, h);
  std::vector<Tile> tiles;
  for (int y0 : TileStarts(h, th, options.tile_overlap))
    for (int x0 : TileStarts(w, tw, options.tile_overlap))
      tiles.push_back(Tile{x0, y0, tw, th, {}});
  return tiles;
}

ImageView<const std::uint8_t> TileView(ImageView<const std::uint8_t> view, const Tile& t) {
  return ImageView<const std::uint8_t>(
      view.Row(t.y0) + static_cast<std::ptrdiff_t>(t.x0) * view.channels, t.width, t.height,
      view.channels, view.stride);
}

// The tile that holds most of `box` (scaled-image pixels).
const Tile& BestTile(const std::vector<Tile>& tiles, const Roi& box) {
  std::size_t best = 0;
  double best_area = -1;
  for (std::size_t i = 0; i < tiles.size(); ++i) {
    const Tile& t = tiles[i];
    const double a = Intersection(box, Roi(t.x0, t.y0, t.x0 + t.width, t.y0 + t.height)).area();
    if (a > best_area) best = i, best_area = a;
  }
  return tiles[best];
}

// A box's outline from its S x S mask probabilities: the pixels of `pixels` (image grid) whose
// bilinearly interpolated probability is >= threshold, where `cells` places the S x S grid on the
// image. Specks below 2 % of the box's pixels are dropped; vertices simplified to 0.5 px.
std::vector<Polygon> PasteOutline(const torch::Tensor& prob, const MaskGrid& cells,
                                  const PixelRect& pixels, float threshold) {
  if (pixels.empty()) return {};
  const int s = static_cast<int>(prob.size(0));
  const auto a = prob.accessor<float, 2>();
  auto sample_at = [s](double centre, double origin, double step, int* i0, int* i1, double* f) {
    const double u = std::clamp((centre - origin) / step - 0.5, 0.0, s - 1.0);
    *i0 = static_cast<int>(u);
    *i1 = std::min(*i0 + 1, s - 1);
    *f = u - *i0;
  };
  ImageU8 mask(pixels.width(), pixels.height(), 1);
  for (int y = 0; y < pixels.height(); ++y) {
    int j0, j1;
    double fy;
    sample_at(pixels.y0 + y + 0.5, cells.y0, cells.sy, &j0, &j1, &fy);
    for (int x = 0; x < pixels.width(); ++x) {
      int i0, i1;
      double fx;
      sample_at(pixels.x0 + x + 0.5, cells.x0, cells.sx, &i0, &i1, &fx);
      const double top = a[j0][i0] + fx * (a[j0][i1] - a[j0][i0]);
      const double bottom = a[j1][i0] + fx * (a[j1][i1] - a[j1][i0]);
      mask(x, y) = top + fy * (bottom - top) >= threshold;
    }
  }
  const int min_pixels = std::max<int>(1, static_cast<int>(0.02 * pixels.area()));
  return TraceOutline(mask.view(),
                      MaskGrid{static_cast<double>(pixels.x0), static_cast<double>(pixels.y0)}, 0.5,
                      min_pixels);
}

// The image pixels whose centre lies inside `box`, clipped to the image.
PixelRect PixelsCentredIn(const Roi& box, int width, int height) {
  const auto first = [](double edge, int limit) {
    return static_cast<int>(std::clamp(std::ceil(edge - 0.5), 0.0, static_cast<double>(limit)));
  };
  return PixelRect{first(box.x0, width), first(box.y0, height), first(box.x1, width),
                   first(box.y1, height)};
}

// Outline vertices moved into the box (tracing and its 0.5 px simplification may reach a fraction
// of a pixel past the box's edges).
void ClampToBox(const Roi& box, std::vector<Polygon>* outline) {
  for (Polygon& polygon : *outline) {
    for (auto& v : polygon) {
      v[0] = std::clamp(v[0], box.x0, box.x1);
      v[1] = std::clamp(v[1], box.y0, box.y1);
    }
  }
}

// Sets the outline of every box of `boxes` (image pixels; `scale` = scaled / image pixels) from
// the mask branch on the features of the tile holding most of it: one batched mask-head call per
// tile.
void AddOutlines(FasterRcnnImpl& net, const std::vector<Tile>& tiles, double scale, int width,
                 int height, float threshold, std::vector<Roi>* boxes) {
  const int s = 2 * net.config().mask_pool_size;
  std::vector<std::vector<int>> per_tile(tiles.size());
  for (std::size_t i = 0; i < boxes->size(); ++i) {
    const Tile& tile = BestTile(tiles, (*boxes)[i].Scaled(scale));
    per_tile[&tile - tiles.data()].push_back(static_cast<int>(i));
  }
  for (std::size_t t = 0; t < tiles.size(); ++t) {
    const std::vector<int>& members = per_tile[t];
    if (members.empty()) continue;
    const Tile& tile = tiles[t];
    std::vector<float> coords;
    coords.reserve(4 * members.size());
    for (const int i : members) {
      const Roi scaled = (*boxes)[i].Scaled(scale);
      for (const double v :
           {scaled.x0 - tile.x0, scaled.y0 - tile.y0, scaled.x1 - tile.x0, scaled.y1 - tile.y0})
        coords.push_back(static_cast<float>(v));
    }
    const torch::Tensor b =
        torch::from_blob(coords.data(), {static_cast<int64_t>(members.size()), 4}, torch::kFloat);
    const torch::Tensor prob = net.MaskProbabilities(tile.features, b).contiguous();
    for (std::size_t k = 0; k < members.size(); ++k) {
      Roi& box = (*boxes)[members[k]];
      const MaskGrid cells{box.x0, box.y0, box.width() / s, box.height() / s};
      box.outline = PasteOutline(prob[static_cast<int64_t>(k)], cells,
                                 PixelsCentredIn(box, width, height), threshold);
      ClampToBox(box, &box.outline);
    }
  }
}

}  // namespace

Detector::NetworkInput Detector::PrepareInput(ImageView<const std::uint8_t> image,
                                              const DetectOptions& options,
                                              const char* what) const {
  ThrowIfInvalid(options.Validate());
  SKYSWEEP_REQUIRE(!image.empty()) << what << ": empty image";
  if (options.num_threads > 0) at::set_num_threads(options.num_threads);
  impl_->net->eval();
  NetworkInput in;
  in.scale = InputScale(image.width, image.height, options);
  in.original = image;
  if (in.scale != 1.0) {
    int w = 0, h = 0;
    in.scaled = Resize(image, in.scale, &w, &h);
  }
  return in;
}

std::vector<Roi> Detector::Detect(ImageView<const std::uint8_t> image,
                                  const DetectOptions& options) const {
  const NetworkInput in = PrepareInput(image, options, "detect");
  const double scale = in.scale;
  const ImageView<const std::uint8_t> view = in.view();
  const int w = view.width, h = view.height;
  const bool masks = options.masks && has_masks();
  // Raw candidates (score >= 0.01 before Soft-NMS; the threshold applies to decayed scores).
  const float kMinRaw = std::min(0.01f, options.score_threshold);
  std::vector<Tile> tiles = Tiles(w, h, options);
  std::vector<Roi> raw;
  for (Tile& t : tiles) {
    for (Roi r : impl_->DetectRaw(TileView(view, t), kMinRaw, options.max_proposals,
                                  masks ? &t.features : nullptr)) {
      r.x0 += t.x0;
      r.x1 += t.x0;
      r.y0 += t.y0;
      r.y1 += t.y0;
      raw.push_back(r);
    }
  }
  SoftNmsOptions nms = options.nms;
  nms.score_threshold = std::max<double>(nms.score_threshold, options.score_threshold);
  nms.max_detections = nms.max_detections > 0 ? std::min(nms.max_detections, options.max_detections)
                                              : options.max_detections;
  std::vector<Roi> kept = SoftNms(raw, nms);
  std::vector<Roi> out;
  for (const Roi& r : kept) {
    const Roi back = r.Scaled(1.0 / scale).Clipped(image.width, image.height);
    if (!back.empty()) out.push_back(back);
  }
  if (masks)
    AddOutlines(*impl_->net, tiles, scale, image.width, image.height, options.mask_threshold, &out);
  return out;
}

bool Detector::has_masks() const { return impl_->net->has_mask_head(); }

void Detector::WarmUp(int width, int height, const DetectOptions& options) const {
  SKYSWEEP_REQUIRE(width > 0 && height > 0)
      << "warm-up: image size " << width << "x" << height << " must be positive";
  // The network's shapes depend on the image size only; a ramp gives the RPN something to rank.
  ImageU8 image(width, height, 3);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      for (int c = 0; c < 3; ++c) image(x, y, c) = static_cast<std::uint8_t>((x + 2 * y + c) & 255);
  const NetworkInput in = PrepareInput(image.view(), options, "warm-up");
  const ImageView<const std::uint8_t> view = in.view();
  if (Tiles(view.width, view.height, options).size() > 1) {
    Detect(image.view(), options);  // tiles of several sizes: Detect warms up each
    return;
  }
  const bool masks = options.masks && has_masks();
  FeatureMaps features;
  impl_->DetectRaw(view, 0.01f, options.max_proposals, masks ? &features : nullptr);
  if (!masks) return;
  torch::NoGradGuard no_grad;
  for (const int n : {8, 16}) {  // MaskBatchBucket's first sizes
    // Boxes of 32 to 256 px, so every pyramid level pools some.
    std::vector<float> coords;
    for (int i = 0; i < n; ++i) {
      const float size = std::min<float>(32 << (i % 4), std::min(view.width, view.height));
      coords.insert(coords.end(), {0.0f, 0.0f, size, size});
    }
    impl_->net->MaskProbabilities(features, torch::from_blob(coords.data(), {n, 4}, torch::kFloat));
  }
}

std::vector<Roi> Detector::Outlines(ImageView<const std::uint8_t> image,
                                    const std::vector<Roi>& boxes,
                                    const DetectOptions& options) const {
  SKYSWEEP_REQUIRE(has_masks()) << "outlines: the detector model has no mask head";
  const NetworkInput in = PrepareInput(image, options, "outlines");
  ValidateRois(boxes, image.width, image.height, "outlines");
  const ImageView<const std::uint8_t> view = in.view();
  std::vector<Tile> tiles = Tiles(view.width, view.height, options);
  {
    torch::NoGradGuard no_grad;
    for (Tile& t : tiles)
      t.features = impl_->net->Features(ImageToTensor(TileView(view, t), impl_->config));
  }
  std::vector<Roi> out = boxes;
  AddOutlines(*impl_->net, tiles, in.scale, image.width, image.height, options.mask_threshold,
              &out);
  return out;
}

// ---- torchvision checkpoints ------------------------------------------------------------------
int LoadTorchvisionCheckpoint(Detector* detector, const std::string& path) {
  SKYSWEEP_CHECK(detector != nullptr);
  std::ifstream in(path, std::ios::binary);
  SKYSWEEP_REQUIRE(in.good()) << path << ": cannot open checkpoint";
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)),
                                std::istreambuf_iterator<char>());
  c10::IValue value;
  try {
    value = torch::pickle_load(bytes);
  } catch (const c10::Error& e) {
    SKYSWEEP_FAIL() << path << ": not a torch.save'd state_dict ("
                    << std::string(e.what_without_backtrace()).substr(0, 200) << ")";
  }
  SKYSWEEP_REQUIRE(value.isGenericDict()) << path << ": expected a state_dict (dict of tensors)";
  std::map<std::string, torch::Tensor> dict;
  for (const auto& item : value.toGenericDict()) {
    if (item.key().isString() && item.value().isTensor())
      dict[item.key().toStringRef()] = item.value().toTensor();
  }
  FasterRcnnImpl& net = *detector->impl()->net;
  torch::NoGradGuard no_grad;
  int copied = 0;
  auto copy = [&](const std::string& name, torch::Tensor& dst) {
    // Our names are "<prefix>.<torchvision name>" with prefix backbone / roi_head.
    const auto dot = name.find('.');
    if (dot == std::string::npos) return;
    const std::string prefix = name.substr(0, dot);
    if (prefix != "backbone" && prefix != "roi_head") return;
    const auto it = dict.find(name.substr(dot + 1));
    if (it == dict.end()) return;
    if (it->second.sizes() != dst.sizes()) {
      SKYSWEEP_LOG(kWarning) << path << ": " << it->first << " has shape " << it->second.sizes()
                             << ", model needs " << dst.sizes() << "; skipped";
      return;
    }
    dst.copy_(it->second.to(dst.scalar_type()));
    ++copied;
  };
  for (auto& p : net.named_parameters()) copy(p.key(), p.value());
  for (auto& b : net.named_buffers()) copy(b.key(), b.value());
  SKYSWEEP_REQUIRE(copied > 0) << path << ": no tensor matches the "
                               << ToString(detector->config().backbone)
                               << " backbone (is it a torchvision "
                               << ToString(detector->config().backbone) << " checkpoint?)";
  SKYSWEEP_LOG(kInfo) << path << ": copied " << copied << " tensors into the backbone";
  return copied;
}

}  // namespace skysweep::detect
