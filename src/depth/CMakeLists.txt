# module depth: selective multi-view plane-sweep depth engine (issue 4).
skysweep_add_library(depth
  SOURCES census.cc census_avx2.cc cost.cc cost_avx2.cc cost_avx512.cc sgm.cc sgm_avx2.cc sgm_avx512.cc
          wta.cc wta_avx2.cc median.cc median_avx2.cc simd.cc depth_options.cc depth_engine.cc
  DEPS skysweep::core opencv_core opencv_imgproc
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
target_include_directories(skysweep_depth PUBLIC ${OpenCV_INCLUDE_DIRS})
# Same float results in every kernel: no contraction into FMA anywhere in the module.
target_compile_options(skysweep_depth PRIVATE -ffp-contract=off)
set_source_files_properties(census_avx2.cc sgm_avx2.cc wta_avx2.cc cost_avx2.cc median_avx2.cc
  PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma;-mpopcnt;-ffp-contract=off")
set_source_files_properties(cost_avx512.cc sgm_avx512.cc
  PROPERTIES COMPILE_OPTIONS "-mavx512f;-mavx512bw;-mavx512vl;-mavx512vpopcntdq;-mavx2;-mfma;-mpopcnt;-ffp-contract=off")

skysweep_add_test(depth_stages_test
  SOURCES depth_stages_test.cc
  DEPS skysweep::depth
  LABELS unit)
skysweep_add_test(depth_engine_test
  SOURCES depth_engine_test.cc
  DEPS skysweep::depth nlohmann_json::nlohmann_json
  LABELS unit)
skysweep_add_test(depth_tsukuba_test
  SOURCES depth_tsukuba_test.cc
  DEPS skysweep::depth opencv_calib3d opencv_imgcodecs
  LABELS data)
# Synthetic flight rendered in memory by skysweep::synth (no shared data needed).
skysweep_add_test(depth_synth_test
  SOURCES depth_synth_test.cc
  DEPS skysweep::depth skysweep::synth
  LABELS unit
  TIMEOUT 120)

skysweep_add_benchmark(depth_stages_benchmark
  SOURCES depth_stages_benchmark.cc
  DEPS skysweep::depth)
