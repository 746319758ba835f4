add_executable(skysweep
  main.cc
  commands/import.cc
  commands/info.cc
  commands/depth.cc
  commands/synth.cc
  commands/train.cc
  commands/eval_detect.cc
  commands/detect.cc
  commands/plot_pr.cc
  commands/run.cc)
target_include_directories(skysweep PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(skysweep PRIVATE skysweep::core skysweep::io skysweep::depth skysweep::synth skysweep::pipeline skysweep::detect_core CLI11::CLI11
  nlohmann_json::nlohmann_json skysweep_compile_options)
if(SKYSWEEP_WITH_TORCH)
  target_link_libraries(skysweep PRIVATE skysweep::detect)
  target_compile_definitions(skysweep PRIVATE SKYSWEEP_WITH_TORCH=1)
endif()
set_target_properties(skysweep PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
install(TARGETS skysweep RUNTIME DESTINATION bin)

# CLI tests run the built binary (error paths, --help).
if(SKYSWEEP_BUILD_TESTS)
  skysweep_add_test(cli_test SOURCES cli_test.cc DEPS skysweep::core)
  target_compile_definitions(cli_test PRIVATE SKYSWEEP_BINARY="$<TARGET_FILE:skysweep>")
  add_dependencies(cli_test skysweep)
endif()

# The shipped detector, found by `skysweep run` at ../share/skysweep/models next to the binary.
install(FILES ${PROJECT_SOURCE_DIR}/models/building_resnet18.skym
        DESTINATION share/skysweep/models OPTIONAL)
