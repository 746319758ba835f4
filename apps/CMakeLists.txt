add_executable(skysweep
  main.cc
  commands/import.cc
  commands/info.cc
  commands/depth.cc
  commands/detect.cc
  commands/synth.cc
  commands/plot_pr.cc
  commands/train.cc
  commands/eval_detect.cc
  commands/run.cc
  commands/change.cc)
target_include_directories(skysweep PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(skysweep PRIVATE skysweep::core skysweep::io skysweep::depth skysweep::synth skysweep::pipeline skysweep::detect_core CLI11::CLI11
  nlohmann_json::nlohmann_json skysweep_compile_options)
if(SKYSWEEP_WITH_TORCH)
  target_compile_definitions(skysweep PRIVATE SKYSWEEP_WITH_TORCH=1)
  add_dependencies(skysweep skysweep_torch)  # `make build` / the tests get the LibTorch module
endif()
set_target_properties(skysweep PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
install(TARGETS skysweep RUNTIME DESTINATION bin)

# CLI tests run the built binary (error paths, --help).
skysweep_add_test(cli_test SOURCES cli_test.cc DEPS skysweep::core)
if(TARGET cli_test)
  target_compile_definitions(cli_test PRIVATE SKYSWEEP_BINARY="$<TARGET_FILE:skysweep>")
  add_dependencies(cli_test skysweep)
endif()

# Kills `skysweep run` (with the shipped detector, so the carried RoIs are restored) at random
# instants and resumes it: the key-frame files must equal the uninterrupted run's.
if(SKYSWEEP_BUILD_TESTS AND SKYSWEEP_WITH_TORCH AND Python3_Interpreter_FOUND)
  add_test(NAME resume_after_kills_test
    COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/eval/resume_after_kills.py
            $<TARGET_FILE:skysweep> --kills 4 --frames 12 --width 320 --height 180
            --out ${PROJECT_BINARY_DIR}/resume_after_kills_test)
  set_tests_properties(resume_after_kills_test PROPERTIES LABELS unit TIMEOUT 600)
endif()

# The shipped detector, found by `skysweep run` at ../share/skysweep/models next to the binary.
install(FILES ${PROJECT_SOURCE_DIR}/models/building_mobilenetv3.skym
        DESTINATION share/skysweep/models OPTIONAL)
