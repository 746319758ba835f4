skysweep_add_library(core
  SOURCES allocator.cc bundle.cc camera.cc logging.cc parallel.cc progress.cc roi.cc timer.cc
  DEPS Eigen3::Eigen Threads::Threads nlohmann_json::nlohmann_json)  # json_checked.h

skysweep_add_test(core_test
  SOURCES camera_test.cc roi_test.cc bundle_test.cc error_test.cc parallel_test.cc allocator_test.cc
  DEPS skysweep::core)
