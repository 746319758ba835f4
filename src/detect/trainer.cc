// Detector training loop (Ruf et al. 2018 Sec. 4.1 on top of Faster R-CNN's approximate joint
// training): data sets mixed by sampling weight, per-set scale sets, flip / 90-degree rotation,
// random tiles of large images, SGD + momentum with linear warm-up and step decay, periodic
// checkpoints (weights, optimizer, RNG state) and resume. Deviation: one image per step and no
// aspect-ratio grouping; tiles cut randomly rather than on the paper's fixed 8 x 8 grid.
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>

#include "detector_impl.h"
#include "faster_rcnn.h"
#include "skysweep/core/error.h"
#include "skysweep/core/logging.h"
#include "skysweep/core/timer.h"
#include "skysweep/detect/training.h"
#include "skysweep/io/image_io.h"
#include "tfjs_import.h"

namespace skysweep::detect {
namespace fs = std::filesystem;

namespace {

struct Example {
  ImageU8 image;
  std::vector<Roi> boxes;
  std::vector<bool> ignore;
};

cv::Mat Header(ImageU8& im) {
  return cv::Mat(im.height(), im.width(), im.channels() == 3 ? CV_8UC3 : CV_8UC1, im.data(),
                 im.stride());
}

ImageU8 FromMat(const cv::Mat& m) {
  ImageU8 out(m.cols, m.rows, m.channels());
  cv::Mat dst = Header(out);
  m.copyTo(dst);
  return out;
}

class ImageCache {
 public:
  const ImageU8& Get(const std::string& path) {
    auto it = cache_.find(path);
    if (it != cache_.end()) return it->second;
    ImageU8 im = ReadImageRgb(path);
    const std::size_t bytes = static_cast<std::size_t>(im.stride()) * im.height();
    if (bytes_ + bytes > kMaxBytes) {
      last_ = std::move(im);
      return last_;
    }
    bytes_ += bytes;
    return cache_.emplace(path, std::move(im)).first->second;
  }

 private:
  static constexpr std::size_t kMaxBytes = std::size_t{1} << 31;  // 2 GiB of decoded images
  std::map<std::string, ImageU8> cache_;
  ImageU8 last_;
  std::size_t bytes_ = 0;
};

// Brightness, contrast, saturation in [1 - j, 1 + j] (in random order of effect: contrast about
// the image mean after brightness), then grey with probability p. RGB in place.
void PhotometricJitter(cv::Mat* rgb, double j, double gray_p, std::mt19937* rng) {
  if (rgb->channels() != 3 || (j <= 0 && gray_p <= 0)) return;
  std::uniform_real_distribution<double> factor(1 - j, 1 + j), unit(0, 1);
  cv::Mat f;
  rgb->convertTo(f, CV_32FC3);
  if (j > 0) {
    f *= factor(*rng);
    const cv::Scalar m = cv::mean(f);
    const double gray_mean = (m[0] + m[1] + m[2]) / 3, c = factor(*rng);
    f = (f - cv::Scalar::all(gray_mean)) * c + cv::Scalar::all(gray_mean);
    cv::Mat g, g3;
    cv::cvtColor(f, g, cv::COLOR_RGB2GRAY);
    cv::cvtColor(g, g3, cv::COLOR_GRAY2RGB);
    const double s = factor(*rng);
    f = g3 + (f - g3) * s;
  }
  if (gray_p > 0 && unit(*rng) < gray_p) {
    cv::Mat g;
    cv::cvtColor(f, g, cv::COLOR_RGB2GRAY);
    cv::cvtColor(g, f, cv::COLOR_GRAY2RGB);
  }
  f.convertTo(*rgb, CV_8UC3);  // saturating
}

using Vertex = std::array<double, 2>;

// Applies a flip / rotation / shift f(x, y) to a box (its corners, re-sorted) and its outline.
template <typename F>
void MapVertices(Roi* b, F f) {
  const Vertex a = f(b->x0, b->y0), c = f(b->x1, b->y1);
  b->x0 = std::min(a[0], c[0]);
  b->x1 = std::max(a[0], c[0]);
  b->y0 = std::min(a[1], c[1]);
  b->y1 = std::max(a[1], c[1]);
  for (Polygon& polygon : b->outline)
    for (Vertex& v : polygon) v = f(v[0], v[1]);
}

// Crop -> scale -> random tile -> flip -> rot90.
Example MakeExample(const DetectionSample& s, const ImageU8& full, double scale, int tile_w,
                    int tile_h, bool flip, int rot, const TrainOptions& options,
                    std::mt19937* rng) {
  cv::Mat src(full.height(), full.width(), full.channels() == 3 ? CV_8UC3 : CV_8UC1,
              const_cast<std::uint8_t*>(full.data()), full.stride());
  if (!s.crop.empty()) {
    SKYSWEEP_REQUIRE(s.crop.x1 <= full.width() && s.crop.y1 <= full.height())
        << s.image_path << ": region [" << s.crop.x0 << "," << s.crop.y0 << "," << s.crop.x1 << ","
        << s.crop.y1 << ") exceeds the image " << full.width() << "x" << full.height();
    src = src(cv::Rect(s.crop.x0, s.crop.y0, s.crop.width(), s.crop.height()));
  }
  SKYSWEEP_REQUIRE(src.cols == s.width && src.rows == s.height)
      << s.image_path << ": image is " << src.cols << "x" << src.rows << ", annotations say "
      << s.width << "x" << s.height;
  cv::Mat m;
  if (scale != 1.0) {
    cv::resize(src, m,
               cv::Size(std::max(1, static_cast<int>(std::lround(src.cols * scale))),
                        std::max(1, static_cast<int>(std::lround(src.rows * scale)))),
               0, 0, scale < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
  } else {
    m = src;
  }
  const double sx = static_cast<double>(m.cols) / src.cols,
               sy = static_cast<double>(m.rows) / src.rows;
  std::vector<Roi> boxes;
  std::vector<bool> ignore;
  for (std::size_t k = 0; k < s.boxes.size(); ++k) {
    boxes.push_back(s.boxes[k].Scaled(sx, sy));
    ignore.push_back(k < s.ignore.size() && s.ignore[k]);
  }
  // Random tile.
  if (m.cols > tile_w || m.rows > tile_h) {
    const int tw = std::min(tile_w, m.cols), th = std::min(tile_h, m.rows);
    const int x0 = std::uniform_int_distribution<int>(0, m.cols - tw)(*rng);
    const int y0 = std::uniform_int_distribution<int>(0, m.rows - th)(*rng);
    m = m(cv::Rect(x0, y0, tw, th));
    std::vector<Roi> nb;
    std::vector<bool> ni;
    for (std::size_t k = 0; k < boxes.size(); ++k) {
      Roi moved = boxes[k];
      MapVertices(&moved, [&](double x, double y) { return Vertex{x - x0, y - y0}; });
      Roi c = moved.Clipped(tw, th);
      if (c.empty() || c.width() < 2 || c.height() < 2) continue;
      c.outline = moved.outline;  // not clamped: the mask target takes the part inside the box
      // Mostly cut-off buildings are neither positive nor negative.
      nb.push_back(c);
      ni.push_back(ignore[k] || c.area() < 0.5 * moved.area());
    }
    boxes = nb;
    ignore = ni;
  }
  cv::Mat out = m.clone();
  if (flip) {
    cv::flip(out, out, 1);
    const double w = out.cols;
    for (Roi& b : boxes) MapVertices(&b, [&](double x, double y) { return Vertex{w - x, y}; });
  }
  for (int k = 0; k < rot; ++k) {  // 90 degrees clockwise: (x, y) -> (H - y, x)
    const double h = out.rows;
    cv::rotate(out, out, cv::ROTATE_90_CLOCKWISE);
    for (Roi& b : boxes) MapVertices(&b, [&](double x, double y) { return Vertex{h - y, x}; });
  }
  PhotometricJitter(&out, options.color_jitter, options.gray_probability, rng);
  Example e;
  e.image = FromMat(out);
  e.boxes = boxes;
  e.ignore = ignore;
  return e;
}

std::string FormatDuration(double s) {
  std::ostringstream os;
  const int t = static_cast<int>(s + 0.5);
  if (t >= 3600) os << t / 3600 << "h";
  os << std::setw(2) << std::setfill('0') << (t / 60) % 60 << "m" << std::setw(2) << t % 60 << "s";
  return os.str();
}

double LearningRate(const TrainOptions& o, int it) {
  double lr = o.base_lr;
  for (int s : o.lr_steps)
    if (it >= s) lr *= o.lr_gamma;
  if (it < o.warmup_iterations) {
    const double a = static_cast<double>(it) / o.warmup_iterations;
    lr *= o.warmup_factor * (1 - a) + a;
  }
  return lr;
}

// train_log.txt in the work folder (appended, flushed per line) and the console.
class TrainLog {
 public:
  explicit TrainLog(const std::string& work_dir)
      : file_((fs::path(work_dir) / "train_log.txt").string(), std::ios::app) {}
  void operator()(const std::string& line) {
    SKYSWEEP_LOG(kInfo) << line;
    file_ << line << '\n';
    file_.flush();
  }

 private:
  std::ofstream file_;
};

// The samples of every data set of the config (each non-empty), in config order.
std::vector<std::vector<DetectionSample>> LoadTrainingData(const TrainOptions& options,
                                                           TrainLog& log) {
  std::vector<std::vector<DetectionSample>> data;
  for (const auto& spec : options.datasets) {
    data.push_back(LoadDataset(spec));
    SKYSWEEP_REQUIRE(!data.back().empty())
        << "dataset '" << spec.name << "' (" << spec.annotations << ") is empty";
    std::size_t nb = 0;
    for (const auto& s : data.back()) nb += s.boxes.size();
    log("dataset '" + spec.name + "': " + std::to_string(data.back().size()) + " images, " +
        std::to_string(nb) + " boxes, weight " + std::to_string(spec.weight));
  }
  return data;
}

// options.pretrained into the backbone: a converted TF.js backbone file for MobileNetV3, a
// torchvision checkpoint for the other backbones.
void LoadPretrainedBackbone(FasterRcnn& net, const TrainOptions& options, TrainLog& log) {
  if (net->mobilenet()) {
    const int n =
        LoadBackboneFile(*net->mobilenet(), options.pretrained, options.model.hard_swish_scale);
    log("pretrained backbone: " + std::to_string(n) + " tensors from " + options.pretrained);
    return;
  }
  // Reuse the public loader on a Detector wrapping a net of the same config.
  std::unique_ptr<Detector> tmp = Detector::Create(options.model, options.seed);
  LoadTorchvisionCheckpoint(tmp.get(), options.pretrained);
  torch::NoGradGuard ng;
  auto src = tmp->impl()->net->named_parameters();
  for (auto& p : net->named_parameters()) p.value().copy_(src[p.key()]);
  auto srcb = tmp->impl()->net->named_buffers();
  for (auto& b : net->named_buffers()) b.value().copy_(srcb[b.key()]);
}

// Data-dependent scales of the pyramid inputs (see FpnImpl): 1 / RMS of each backbone output over
// the first images of every data set at their first scale, backbone in eval mode.
void CalibratePyramidInputs(FasterRcnn& net, const std::vector<std::vector<DetectionSample>>& data,
                            const TrainOptions& options, TrainLog& log) {
  std::vector<std::vector<torch::Tensor>> outputs;
  torch::NoGradGuard no_grad;
  net->mobilenet()->eval();
  for (std::size_t d = 0; d < data.size(); ++d) {
    for (std::size_t i = 0; i < std::min<std::size_t>(4, data[d].size()); ++i) {
      const DetectionSample& s = data[d][i];
      std::mt19937 crop_rng(static_cast<unsigned>(i));
      const Example ex =
          MakeExample(s, ReadImageRgb(s.image_path), options.datasets[d].scales[0],
                      options.max_side, options.max_side, false, 0, TrainOptions(), &crop_rng);
      outputs.push_back(net->mobilenet()->forward(ImageToTensor(ex.image.view(), options.model)));
    }
  }
  net->fpn()->SetInputScales(outputs);
  std::ostringstream os;
  os << "pyramid input scales (1 / RMS of the backbone outputs):";
  for (int64_t l = 0; l < net->fpn()->input_scale.size(0); ++l)
    os << " " << net->fpn()->input_scale[l].item<double>();
  log(os.str());
}

// Every weight from options.init_model (same backbone; each tensor's shape checked).
void InitialiseFromModel(FasterRcnn& net, const TrainOptions& options, TrainLog& log) {
  torch::serialize::InputArchive archive;
  OpenModelArchive(options.init_model, &archive);
  const DetectorConfig init = ReadConfigFromArchive(archive, options.init_model);
  SKYSWEEP_REQUIRE(init.backbone == options.model.backbone)
      << options.init_model << ": init_model has backbone " << ToString(init.backbone)
      << ", the config trains " << ToString(options.model.backbone);
  // A model without a mask head may start one that has it (the mask branch keeps its init).
  const bool new_mask_head = options.model.mask_head && !init.mask_head;
  LoadNetWeights(*net, archive, options.init_model, new_mask_head ? "mask_head." : "");
  log("initialised weights from " + options.init_model +
      (new_mask_head ? " (the mask head starts from random weights)" : ""));
}

// checkpoint.pt: config, weights, optimizer state, iteration and sampling RNG, written atomically.
void SaveCheckpoint(const std::string& path, const FasterRcnn& net, const TrainOptions& options,
                    torch::optim::SGD& sgd, int iteration, const std::mt19937& rng) {
  torch::serialize::OutputArchive archive;
  archive.write("config_json", c10::IValue(options.model.ToJson()));
  for (const auto& p : net->named_parameters()) archive.write("p." + p.key(), p.value().detach());
  for (const auto& b : net->named_buffers()) archive.write("b." + b.key(), b.value().detach());
  torch::serialize::OutputArchive opt;
  sgd.save(opt);
  archive.write("optimizer", opt);
  archive.write("iteration", c10::IValue(static_cast<int64_t>(iteration)));
  std::ostringstream rs;
  rs << rng;
  archive.write("rng", c10::IValue(rs.str()));
  WriteFileAtomically(path, [&](const std::string& temp) { archive.save_to(temp); });
}

// Restores what SaveCheckpoint wrote; returns the iteration to continue from.
int RestoreCheckpoint(const std::string& path, FasterRcnn& net, torch::optim::SGD& sgd,
                      std::mt19937* rng) {
  torch::serialize::InputArchive archive;
  OpenModelArchive(path, &archive);  // one-line error for a truncated / foreign file
  LoadNetWeights(*net, archive, path);
  torch::serialize::InputArchive opt;
  SKYSWEEP_REQUIRE(archive.try_read("optimizer", opt)) << path << ": no optimizer state";
  sgd.load(opt);
  c10::IValue it_value, rng_value;
  SKYSWEEP_REQUIRE(archive.try_read("iteration", it_value) && archive.try_read("rng", rng_value))
      << path << ": no iteration / rng state";
  std::istringstream rs(rng_value.toStringRef());
  rs >> *rng;
  return static_cast<int>(it_value.toInt());
}

// One training step's input: an augmented example as a tensor with its boxes and ignore flags.
struct TrainingInput {
  torch::Tensor image;
  torch::Tensor boxes;                         // [n, 4] x0, y0, x1, y1
  torch::Tensor ignore;                        // [n] bool
  std::vector<std::vector<Polygon>> outlines;  // [n], empty = no mask
};

// Draws a data set (by weight), an image, a scale, flip and rotation, and cuts the example.
TrainingInput SampleTrainingInput(const std::vector<std::vector<DetectionSample>>& data,
                                  std::discrete_distribution<int>& pick_set, ImageCache& cache,
                                  const TrainOptions& options, std::mt19937* rng) {
  const int d = pick_set(*rng);
  const DatasetSpec& spec = options.datasets[d];
  const DetectionSample& s =
      data[d][std::uniform_int_distribution<std::size_t>(0, data[d].size() - 1)(*rng)];
  const double scale =
      spec.scales[std::uniform_int_distribution<std::size_t>(0, spec.scales.size() - 1)(*rng)];
  const bool flip = options.flip && std::uniform_int_distribution<int>(0, 1)(*rng) == 1;
  const int rot = options.rotate90 ? std::uniform_int_distribution<int>(0, 3)(*rng) : 0;
  const int tw = spec.tile_width > 0 ? spec.tile_width : options.max_side;
  const int th = spec.tile_height > 0 ? spec.tile_height : options.max_side;
  const Example ex =
      MakeExample(s, cache.Get(s.image_path), scale, tw, th, flip, rot, options, rng);
  TrainingInput in;
  in.image = ImageToTensor(ex.image.view(), options.model);
  in.boxes = torch::zeros({static_cast<int64_t>(ex.boxes.size()), 4});
  in.ignore = torch::zeros({static_cast<int64_t>(ex.boxes.size())}, torch::kBool);
  for (std::size_t k = 0; k < ex.boxes.size(); ++k) {
    const Roi& b = ex.boxes[k];
    in.boxes[k] = torch::tensor({static_cast<float>(b.x0), static_cast<float>(b.y0),
                                 static_cast<float>(b.x1), static_cast<float>(b.y1)});
    in.ignore[k] = static_cast<bool>(ex.ignore[k]);
    in.outlines.push_back(b.outline);
  }
  return in;
}

// Mean losses over the iterations since the last log line, and the speed over that window.
class LossWindow {
 public:
  void Add(const DetectionLosses& losses, const torch::Tensor& total) {
    sum_[0] += total.item<double>();
    sum_[1] += losses.rpn_cls.item<double>();
    sum_[2] += losses.rpn_box.item<double>();
    sum_[3] += losses.head_cls.item<double>();
    sum_[4] += losses.head_box.item<double>();
    if (losses.mask.defined()) {
      sum_[5] += losses.mask.item<double>();
      has_mask_ = true;
    }
    ++n_;
  }
  double MeanTotal() const { return sum_[0] / n_; }
  // "it 100/4300  loss ... (rpn_cls ... )  lr ...  2.10 it/s  ETA 34m00s"; restarts the window.
  std::string LineAndRestart(int done, int iterations, double lr) {
    const double ips = n_ / std::max(1e-9, timer_.ElapsedSeconds());
    std::ostringstream os;
    os << std::fixed << std::setprecision(4) << "it " << done << "/" << iterations << "  loss "
       << sum_[0] / n_ << " (rpn_cls " << sum_[1] / n_ << " rpn_box " << sum_[2] / n_ << " cls "
       << sum_[3] / n_ << " box " << sum_[4] / n_;
    if (has_mask_) os << " mask " << sum_[5] / n_;
    os << ")  lr " << std::setprecision(5) << lr << std::setprecision(2) << "  " << ips
       << " it/s  ETA " << FormatDuration((iterations - done) / std::max(1e-9, ips));
    for (double& v : sum_) v = 0;
    n_ = 0;
    timer_.Restart();
    return os.str();
  }

 private:
  double sum_[6] = {0, 0, 0, 0, 0, 0};
  bool has_mask_ = false;
  int n_ = 0;
  Timer timer_;
};

// The network: random init (seeded), then the pretrained backbone, the pyramid calibration and an
// initial model, each unless a checkpoint is resumed (it holds all of them); then the frozen
// parts and the folded backbone scales the options ask for.
FasterRcnn MakeNetwork(const TrainOptions& options,
                       const std::vector<std::vector<DetectionSample>>& data, bool resuming,
                       TrainLog& log) {
  torch::manual_seed(options.seed);
  FasterRcnn net(options.model);
  if (!options.pretrained.empty()) LoadPretrainedBackbone(net, options, log);
  if (!options.pretrained.empty() && net->mobilenet() && !resuming && options.init_model.empty()) {
    CalibratePyramidInputs(net, data, options, log);
  }
  if (!options.init_model.empty() && !resuming) InitialiseFromModel(net, options, log);
  if (options.train_mask_head_only) {
    net->FreezeAllButMaskHead();
    log("training the mask head only (every other weight frozen)");
  }
  if (options.plain_folded_steps && net->mobilenet()) {
    net->mobilenet()->MultiplyScalesIntoWeights();
    log("backbone scales multiplied into its weights (SGD steps on the plain weights)");
  }
  return net;
}

torch::optim::SGDOptions SgdOptions(const TrainOptions& options, double lr) {
  return torch::optim::SGDOptions(lr).momentum(options.momentum).weight_decay(options.weight_decay);
}

// Two parameter groups: the rest (pyramid, RPN, heads) at base_lr, then the trainable backbone
// blocks, when there are any, at base_lr x backbone_lr_factor (*num_backbone: their tensors).
std::vector<torch::optim::OptimizerParamGroup> ParameterGroups(FasterRcnn& net,
                                                               const TrainOptions& options,
                                                               std::size_t* num_backbone) {
  auto [backbone_params, head_params] = net->TrainableParameterGroups();
  std::vector<torch::optim::OptimizerParamGroup> groups;
  groups.emplace_back(head_params, std::make_unique<torch::optim::SGDOptions>(
                                       SgdOptions(options, options.base_lr)));
  if (!backbone_params.empty())
    groups.emplace_back(backbone_params,
                        std::make_unique<torch::optim::SGDOptions>(
                            SgdOptions(options, options.base_lr * options.backbone_lr_factor)));
  *num_backbone = backbone_params.size();
  return groups;
}

// One SGD step at learning rate lr (the backbone group at lr x backbone_lr_factor) on one input;
// returns the losses and their total in *loss.
DetectionLosses TrainStep(FasterRcnn& net, torch::optim::SGD& sgd, const TrainingInput& in,
                          const TrainOptions& options, int it, double lr, std::mt19937* rng,
                          torch::Tensor* loss_out) {
  for (std::size_t g = 0; g < sgd.param_groups().size(); ++g)
    static_cast<torch::optim::SGDOptions&>(sgd.param_groups()[g].options())
        .lr(g == 0 ? lr : lr * options.backbone_lr_factor);
  const DetectionLosses losses = net->ForwardTrain(in.image, in.boxes, in.ignore, rng, in.outlines);
  const torch::Tensor loss = losses.Total();
  SKYSWEEP_REQUIRE(std::isfinite(loss.item<double>()))
      << "training diverged at iteration " << it << " (loss " << loss.item<double>()
      << "); lower base_lr";
  sgd.zero_grad();
  // Training the mask head only, an image without a masked foreground RoI has no gradient.
  if (loss.requires_grad()) loss.backward();
  if (options.grad_clip > 0)
    for (auto& group : sgd.param_groups())
      torch::nn::utils::clip_grad_norm_(group.params(), options.grad_clip);
  sgd.step();
  *loss_out = loss;
  return losses;
}

}  // namespace

TrainResult RunTrain(const TrainOptions& options) {
  ThrowIfInvalid(options.Validate());
  at::set_num_threads(options.num_threads);
  const std::string work_dir = options.work_dir.empty()
                                   ? fs::absolute(options.output_model).parent_path().string()
                                   : options.work_dir;
  EnsureDirectory(work_dir);
  const std::string checkpoint = (fs::path(work_dir) / "checkpoint.pt").string();
  TrainLog log(work_dir);
  const std::vector<std::vector<DetectionSample>> data = LoadTrainingData(options, log);

  const bool resuming = options.resume && fs::exists(checkpoint);
  FasterRcnn net = MakeNetwork(options, data, resuming, log);
  std::size_t num_backbone = 0;
  const std::vector<torch::optim::OptimizerParamGroup> groups =
      ParameterGroups(net, options, &num_backbone);
  torch::optim::SGD sgd(groups, SgdOptions(options, options.base_lr));
  std::mt19937 rng(options.seed);
  int it = 0;
  if (resuming) {
    it = RestoreCheckpoint(checkpoint, net, sgd, &rng);
    if (options.plain_folded_steps && net->mobilenet())
      net->mobilenet()->MultiplyScalesIntoWeights();
    log("resumed from " + checkpoint + " at iteration " + std::to_string(it));
  }
  if (num_backbone > 0)
    log("fine-tuning " + std::to_string(num_backbone) + " backbone tensors at lr x " +
        std::to_string(options.backbone_lr_factor));

  log("training " + std::string(ToString(options.model.backbone)) + " for " +
      std::to_string(options.iterations) + " iterations on " + std::to_string(options.num_threads) +
      " thread(s), seed " + std::to_string(options.seed));
  net->SetTraining(true);
  ImageCache cache;
  std::vector<double> weights;
  for (const auto& spec : options.datasets) weights.push_back(spec.weight);
  std::discrete_distribution<int> pick_set(weights.begin(), weights.end());
  Timer total;
  LossWindow window;
  TrainResult result;
  for (; it < options.iterations; ++it) {
    if (options.time_limit_s > 0 && total.ElapsedSeconds() > options.time_limit_s) {
      result.stopped_by_time_limit = true;
      log("time limit reached at iteration " + std::to_string(it));
      break;
    }
    const TrainingInput in = SampleTrainingInput(data, pick_set, cache, options, &rng);
    const double lr = LearningRate(options, it);
    torch::Tensor loss;
    const DetectionLosses losses = TrainStep(net, sgd, in, options, it, lr, &rng, &loss);
    window.Add(losses, loss);
    if ((it + 1) % options.log_every == 0 || it + 1 == options.iterations) {
      result.mean_loss_last = window.MeanTotal();
      log(window.LineAndRestart(it + 1, options.iterations, lr));
    }
    if ((it + 1) % options.checkpoint_every == 0)
      SaveCheckpoint(checkpoint, net, options, sgd, it + 1, rng);
  }
  result.iterations_done = it;
  result.seconds = total.ElapsedSeconds();
  SaveCheckpoint(checkpoint, net, options, sgd, it, rng);
  net->eval();
  SaveNet(*net, options.model, options.output_model, true);
  log("saved " + options.output_model + " after " + std::to_string(it) + " iterations, " +
      FormatDuration(result.seconds) + " this run");
  return result;
}

}  // namespace skysweep::detect
