skysweep_add_library(pipeline
  SOURCES depth_job.cc frame_feed.cc frame_input.cc key_frame_job.cc key_frames.cc pipeline.cc report.cc
          roi_source_detector.cc roi_source_files.cc
  DEPS skysweep::core skysweep::io skysweep::depth
  PRIVATE_DEPS nlohmann_json::nlohmann_json ${OpenCV_LIBS})
target_compile_definitions(skysweep_pipeline PRIVATE
  SKYSWEEP_SOURCE_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
if(SKYSWEEP_WITH_TORCH)
  target_link_libraries(skysweep_pipeline PRIVATE skysweep::detect)
  target_compile_definitions(skysweep_pipeline PRIVATE SKYSWEEP_WITH_TORCH=1)
endif()

skysweep_add_test(pipeline_test
  SOURCES key_frames_test.cc frame_feed_test.cc report_test.cc pipeline_test.cc key_frame_job_test.cc
  DEPS skysweep::pipeline skysweep::io skysweep::synth nlohmann_json::nlohmann_json)

# Opens the run report in headless Chromium (skips without it).
skysweep_add_test(report_browser_test
  SOURCES report_browser_test.cc
  DEPS skysweep::pipeline skysweep::io skysweep::synth
  LABELS slow)
