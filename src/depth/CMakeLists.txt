# module depth: selective multi-view plane-sweep depth engine.
skysweep_add_library(depth
  SOURCES census.cc census_avx2.cc census_avx512.cc cost.cc cost_avx2.cc cost_avx512.cc sgm.cc sgm_avx2.cc sgm_avx512.cc
          wta.cc wta_avx2.cc median.cc median_avx2.cc simd.cc preprocess.cc domains.cc line_mask.cc line_segments.cc
          warp_table.cc depth_conversion.cc depth_options.cc coarse_to_fine.cc sgm_band_avx2.cc
          depth_engine.cc
  DEPS skysweep::core nlohmann_json::nlohmann_json
  PRIVATE_DEPS opencv_core opencv_imgproc)
# Same float results in every kernel: no contraction into FMA anywhere in the module.
target_compile_options(skysweep_depth PRIVATE -ffp-contract=off)
# The SIMD files (*_avx2.cc, *_avx512.cc) select their instruction set per function region
# (simd_target.h), not by per-file -m flags; simd_odr_check proves no shared COMDAT got AVX code.
if(SKYSWEEP_BUILD_TESTS)
  add_test(NAME simd_odr_check
    COMMAND ${CMAKE_COMMAND} "-DOBJECTS=$<TARGET_OBJECTS:skysweep_depth>" -DNM=${CMAKE_NM}
            -DOBJDUMP=${CMAKE_OBJDUMP} -P ${PROJECT_SOURCE_DIR}/cmake/CheckSimdComdats.cmake)
  set_tests_properties(simd_odr_check PROPERTIES LABELS unit TIMEOUT 120)
endif()

skysweep_add_test(depth_stages_test
  SOURCES depth_stages_test.cc band_stages_test.cc
  DEPS skysweep::depth
  LABELS unit)
# The engine's own stages (domains, warp table, line mask, depth conversion, preprocessing).
skysweep_add_test(depth_engine_parts_test
  SOURCES domains_test.cc warp_table_test.cc line_mask_test.cc depth_conversion_test.cc
          preprocess_test.cc
  DEPS skysweep::depth
  LABELS unit)
skysweep_add_test(depth_engine_test
  SOURCES depth_engine_test.cc
  DEPS skysweep::depth nlohmann_json::nlohmann_json
  LABELS unit)
# LSD against OpenCV's detector on the shared data's images.
skysweep_add_test(line_segments_test
  SOURCES line_segments_test.cc
  DEPS skysweep::depth opencv_imgproc opencv_imgcodecs
  LABELS data)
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
