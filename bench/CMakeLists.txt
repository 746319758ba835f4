# End-to-end benchmarks (Google Benchmark). bench/run_benchmarks.sh BUILD_DIR runs them.
skysweep_add_benchmark(depth_benchmark
  SOURCES depth_benchmark.cc
  DEPS skysweep::depth skysweep::io opencv_calib3d opencv_imgproc
  # the OpenCV bridge (opencv_image.h) for the peer, the Herz-Jesu bundle (herzjesu_test_data.h)
  INCLUDES ${PROJECT_SOURCE_DIR}/src/io ${PROJECT_SOURCE_DIR}/src/depth)
# Accuracy against ground truth with the peer in the same run (eval/depth_accuracy.cc).
skysweep_add_benchmark(depth_accuracy_eval
  SOURCES ${PROJECT_SOURCE_DIR}/eval/depth_accuracy.cc
  DEPS skysweep::depth skysweep::io skysweep::synth opencv_calib3d opencv_imgcodecs opencv_imgproc
  # the Tsukuba data and peer (tsukuba_test_data.h), the test scene, the OpenCV bridge
  INCLUDES ${PROJECT_SOURCE_DIR}/src/depth ${PROJECT_SOURCE_DIR}/src/io)
# Building masks filtering the depth, against ground truth (eval/mask_filter_eval.cc; LibTorch).
if(SKYSWEEP_WITH_TORCH)
  skysweep_add_benchmark(mask_filter_eval
    SOURCES ${PROJECT_SOURCE_DIR}/eval/mask_filter_eval.cc
    DEPS skysweep::depth skysweep::detect skysweep::io skysweep::synth ${TORCH_LIBRARIES})
endif()
