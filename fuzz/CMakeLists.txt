# libFuzzer targets, one per reader (configure with clang and -DSKYSWEEP_BUILD_FUZZERS=ON; see
# `make fuzz` and docs/reliability.md). The whole tree is compiled with
# -fsanitize=fuzzer-no-link,address,undefined (top-level CMakeLists.txt); the targets link the
# libFuzzer driver. `fuzzers` builds them all.
add_custom_target(fuzzers)

function(skysweep_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} skysweep_compile_options)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  add_dependencies(fuzzers ${name})
endfunction()

skysweep_add_fuzzer(fuzz_colmap_text DEPS skysweep::io)
skysweep_add_fuzzer(fuzz_colmap_binary DEPS skysweep::io)
skysweep_add_fuzzer(fuzz_strecha_camera DEPS skysweep::io)
skysweep_add_fuzzer(fuzz_pfm DEPS skysweep::io)
skysweep_add_fuzzer(fuzz_image DEPS skysweep::io)
skysweep_add_fuzzer(fuzz_roi_json DEPS skysweep::io)
skysweep_add_fuzzer(fuzz_coco DEPS skysweep::detect_core)
skysweep_add_fuzzer(fuzz_voc DEPS skysweep::detect_core)
skysweep_add_fuzzer(fuzz_cityscapes DEPS skysweep::detect_core)
skysweep_add_fuzzer(fuzz_box_csv DEPS skysweep::detect_core)
skysweep_add_fuzzer(fuzz_options_json
  DEPS skysweep::depth skysweep::detect_core skysweep::synth nlohmann_json::nlohmann_json)
skysweep_add_fuzzer(fuzz_city_obj DEPS skysweep::change)
skysweep_add_fuzzer(fuzz_city_gml DEPS skysweep::change)
skysweep_add_fuzzer(fuzz_city_transform DEPS skysweep::change)
skysweep_add_fuzzer(fuzz_run_journal DEPS skysweep::pipeline nlohmann_json::nlohmann_json)
skysweep_add_fuzzer(fuzz_run_state DEPS skysweep::pipeline skysweep::change)
