# module detect (issue 5): Faster R-CNN building detector.
#   skysweep::detect_core  LibTorch-free parts (Soft-NMS, anchors, AP, data readers): fast to build.
#   skysweep::detect       the LibTorch model, training and inference (torch only in these .cc).
skysweep_add_library(detect_core
  SOURCES soft_nms.cc box_coding.cc detection_eval.cc datasets.cc
  DEPS skysweep::core
  PRIVATE_DEPS nlohmann_json::nlohmann_json)

skysweep_add_test(detect_core_test
  SOURCES detect_core_test.cc
  DEPS skysweep::detect_core)
