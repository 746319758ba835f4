// Training and evaluation of the building detector (Ruf et al. 2018, Sec. 3.1 / 4.1): several
// data sets in one run, each with its own scale set and sampling weight; horizontal flip, 90
// degree rotation and random scale augmentation; random tiles of large images; approximate joint
// training with SGD + momentum, linear warm-up and step decay; checkpoints and resume.
// One image per iteration (as the paper). Options serialise to JSON (`skysweep train --config`).
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "skysweep/core/error.h"
#include "skysweep/detect/datasets.h"
#include "skysweep/detect/detection_eval.h"
#include "skysweep/detect/detector.h"

namespace skysweep::detect {

enum class DatasetType { kCoco, kVoc, kCityscapes, kBoxCsv };
std::string_view ToString(DatasetType type);
DatasetType DatasetTypeFromString(std::string_view name);  // coco | voc | cityscapes | box_csv

struct DatasetSpec {
  std::string name;  // for logs
  DatasetType type = DatasetType::kCoco;
  // coco: the JSON file; voc: the Annotations folder; cityscapes: the gtFine/<split> folder;
  // box_csv: the CSV file.
  std::string annotations;
  // coco / voc / cityscapes: the image folder (coco: empty = the JSON's folder); box_csv: the
  // image.
  std::string images;
  std::vector<std::string> categories;  // class / label filter (empty = reader default)
  std::vector<PixelRect> regions;       // box_csv: one sample per region
  double min_area = 0;                  // boxes below this area (source px^2) are dropped. >= 0
  std::vector<double> scales = {1.0};   // each iteration picks one at random. Each in (0, 4]
  double weight = 1.0;                  // sampling weight among data sets. > 0
  // Random crop of this size (after scaling) when the image is larger (the paper tiled large
  // images). 0 = TrainOptions::max_side.
  int tile_width = 0, tile_height = 0;

  FieldError Validate() const;
};
std::vector<DetectionSample> LoadDataset(const DatasetSpec& spec);
// One data set as a JSON object (the entries of TrainOptions' "datasets").
DatasetSpec DatasetSpecFromJson(const std::string& text, const std::string& source_name);

struct TrainOptions {
  DetectorConfig model;
  std::vector<DatasetSpec> datasets;
  std::string output_model;  // final model file (float16 weights)
  std::string work_dir;      // checkpoint.pt and train_log.txt; empty = output's folder
  // Optional pretrained backbone: a torchvision ImageNet checkpoint (resnet18, vgg16) or a
  // skysweep backbone file from `skysweep import tfjs-backbone` (mobilenet_v3_large_075).
  std::string pretrained;
  // Optional skysweep model file (.skym) or training checkpoint (checkpoint.pt) whose weights start
  // this run: fine-tuning, or continuing a shipped model with a new schedule. Only the weights are
  // taken (iteration, optimizer state and RNG start fresh); its architecture must equal `model`'s.
  // Exclusive with `pretrained`; ignored when `resume` finds a checkpoint (that one wins).
  std::string init_model;
  int iterations = 2000;               // total SGD steps (one image each). >= 1
  double base_lr = 0.01;               // > 0
  double momentum = 0.9;               // [0, 1)
  double weight_decay = 1e-4;          // >= 0
  int warmup_iterations = 100;         // linear warm-up from warmup_factor * base_lr. >= 0
  double warmup_factor = 0.1;          // (0, 1]
  std::vector<int> lr_steps = {1500};  // iterations at which lr *= lr_gamma
  double lr_gamma = 0.1;               // (0, 1]
  double grad_clip = 10.0;             // max gradient norm per parameter group; 0 = off
  // Learning rate of the trainable backbone blocks relative to base_lr (its own SGD parameter
  // group, clipped on its own). (0, 1]
  double backbone_lr_factor = 1.0;
  // MobileNetV3 folded convolutions store W = W' * s (s per output channel, 1e-6..78 in the
  // imported weights), so an SGD step on W' moves W by s^2 times the plain step. true multiplies
  // s into the weights before training (s = 1): SGD then steps on the plain weights.
  bool plain_folded_steps = false;
  unsigned seed = 1;     // fixed seed => repeatable run (same thread count)
  bool flip = true;      // random horizontal flip
  bool rotate90 = true;  // random rotation by k * 90 degrees
  // Photometric jitter for sensors that differ: brightness, contrast and saturation each scaled
  // by a random factor in [1 - j, 1 + j]. [0, 1); 0 = off.
  double color_jitter = 0.0;
  // Probability of turning a training image into grey (single-band aerial sensors). [0, 1]
  double gray_probability = 0.0;
  int max_side = 800;          // default tile side for images larger than this. >= 64
  int checkpoint_every = 200;  // iterations between checkpoints. >= 1
  bool resume = false;         // continue from work_dir/checkpoint.pt when present
  int num_threads = 1;         // at::set_num_threads. >= 1
  int log_every = 10;          // progress line period. >= 1
  double time_limit_s = 0;     // stop (and save) after this wall time; 0 = none
  // Train only the mask branch (model.mask_head), every other weight frozen: adds masks to a
  // trained detector (init_model) without changing its boxes. Data sets without outlines
  // (Roi::outline) contribute nothing to the mask loss.
  bool train_mask_head_only = false;

  FieldError Validate() const;
  std::string ToJson() const;
  static TrainOptions FromJson(const std::string& text, const std::string& source_name);
};

struct TrainResult {
  int iterations_done = 0;
  double seconds = 0;
  double mean_loss_last = 0;  // mean total loss of the last log window
  bool stopped_by_time_limit = false;
};
TrainResult RunTrain(const TrainOptions& options);

struct EvalDetectOptions {
  std::string model;                     // model file
  std::vector<DetectionSample> samples;  // ground truth (images + boxes)
  DetectOptions detect;                  // score_threshold defaults to 0.01 here for full PR curves
  std::string out_dir;  // metrics.json, pr_curve.csv, pr_curve.png, detections.json
  std::string title = "building detector";

  EvalDetectOptions() { detect.score_threshold = 0.01f; }
};
DetectionEvalResult RunEvalDetect(const EvalDetectOptions& options);

// PR curve plot (OpenCV drawing), RGB image of width x height.
ImageU8 DrawPrCurve(const PrecisionRecall& pr, const std::string& title, double ap50,
                    int width = 640, int height = 480);

// Several PR curves in one plot (e.g. the paper's Conf1/2/3), one colour each, with a legend of
// "label  AP50 = x" where AP50 is the VOC all-point area of that curve. At most 8 curves.
struct PrSeries {
  std::string label;
  PrecisionRecall pr;
};
ImageU8 DrawPrCurves(const std::vector<PrSeries>& series, const std::string& title, int width = 640,
                     int height = 480);

}  // namespace skysweep::detect
