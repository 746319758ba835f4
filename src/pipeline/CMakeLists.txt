find_package(ZLIB REQUIRED)
skysweep_add_library(pipeline
  SOURCES change_run.cc depth_job.cc detect_job.cc frame_feed.cc frame_input.cc key_frame_job.cc key_frames.cc mask_filter.cc
          camera_catalog.cc key_frame_writer.cc pipeline.cc report.cc roi_source_files.cc roi_tracker.cc run_journal.cc
          run_options.cc torch_module.cc
  DEPS skysweep::core skysweep::io skysweep::depth skysweep::change skysweep::detect_core
       nlohmann_json::nlohmann_json
  PRIVATE_DEPS ${OpenCV_LIBS} ${CMAKE_DL_LIBS} ZLIB::ZLIB)  # ZLIB: CRC-32 of the state files
target_compile_definitions(skysweep_pipeline PRIVATE
  SKYSWEEP_SOURCE_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
if(SKYSWEEP_WITH_TORCH)
  # The detector is reached through the LibTorch module (torch_module.h), built below.
  target_compile_definitions(skysweep_pipeline PRIVATE SKYSWEEP_WITH_TORCH=1
    SKYSWEEP_TORCH_MODULE_BUILD_PATH="${PROJECT_BINARY_DIR}/lib/skysweep/libskysweep_torch.so"
    SKYSWEEP_TORCH_MODULE_INSTALL_PATH="${CMAKE_INSTALL_PREFIX}/lib/skysweep/libskysweep_torch.so")
endif()

# The LibTorch module (torch_module.h): training, evaluation, the detector and the detector RoI
# source, loaded by the program and the Python package only when they are used. It keeps its own
# copies of the skysweep libraries private (--exclude-libs) and exports one entry point.
if(SKYSWEEP_WITH_TORCH)
  add_library(skysweep_torch MODULE torch_module_main.cc roi_source_detector.cc)
  target_include_directories(skysweep_torch PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(skysweep_torch PRIVATE skysweep::detect skysweep::pipeline skysweep::core
    ${TORCH_LIBRARIES} skysweep_compile_options)
  target_link_options(skysweep_torch PRIVATE -Wl,--exclude-libs,ALL -Wl,--no-undefined)
  set_target_properties(skysweep_torch PROPERTIES
    LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib/skysweep)
  install(TARGETS skysweep_torch LIBRARY DESTINATION lib/skysweep)
endif()

skysweep_add_test(pipeline_test
  SOURCES key_frames_test.cc frame_feed_test.cc report_test.cc pipeline_test.cc key_frame_job_test.cc
          roi_tracker_test.cc change_run_test.cc resume_test.cc detect_job_test.cc
  DEPS skysweep::pipeline skysweep::io skysweep::synth nlohmann_json::nlohmann_json
       opencv_imgcodecs)
if(SKYSWEEP_WITH_TORCH AND TARGET pipeline_test)
  # detect_job_test runs the shipped detector through the LibTorch module.
  target_compile_definitions(pipeline_test PRIVATE SKYSWEEP_WITH_TORCH=1)
  add_dependencies(pipeline_test skysweep_torch)
endif()

# Opens the run report in headless Chromium (skips without it).
skysweep_add_test(report_browser_test
  SOURCES report_browser_test.cc
  DEPS skysweep::pipeline skysweep::io skysweep::synth
  LABELS slow)
