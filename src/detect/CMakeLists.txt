# module detect (issue 5): Faster R-CNN building detector.
#   skysweep::detect_core  LibTorch-free parts (Soft-NMS, anchors, AP, data readers): fast to build.
#   skysweep::detect       the LibTorch model, training and inference (torch only in these .cc).
skysweep_add_library(detect_core
  SOURCES soft_nms.cc box_coding.cc detection_eval.cc datasets.cc detector_config.cc training_options.cc pr_plot.cc
  DEPS skysweep::core
  PRIVATE_DEPS nlohmann_json::nlohmann_json pugixml::pugixml opencv_core opencv_imgproc)

skysweep_add_test(detect_core_test
  SOURCES detect_core_test.cc
  DEPS skysweep::detect_core)

if(NOT SKYSWEEP_WITH_TORCH)
  return()
endif()

# The LibTorch network. Torch headers appear only in these TUs (and private src/detect headers).
skysweep_add_library(detect
  SOURCES roi_ops.cc faster_rcnn.cc detector.cc trainer.cc evaluate.cc
  DEPS skysweep::detect_core skysweep::core
  PRIVATE_DEPS skysweep::io ${TORCH_LIBRARIES} opencv_core opencv_imgproc nlohmann_json::nlohmann_json)

skysweep_add_test(detect_torch_test
  SOURCES detect_torch_test.cc
  DEPS skysweep::detect skysweep::io ${TORCH_LIBRARIES})

skysweep_add_test(detect_overfit_test
  SOURCES detect_overfit_test.cc
  DEPS skysweep::detect skysweep::io
  LABELS slow
  TIMEOUT 900)

skysweep_add_benchmark(detector_benchmark
  SOURCES detector_benchmark.cc
  DEPS skysweep::detect)
