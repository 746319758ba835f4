# module change: city models (OBJ, CityGML), their rendering into key-frames, per-building change
# evidence, its fusion over a sequence.
skysweep_add_library(change
  SOURCES city_model.cc city_model_citygml.cc model_view.cc change_analysis.cc change_fusion.cc
          change_overlay.cc registration.cc
  DEPS skysweep::core skysweep::io skysweep::synth nlohmann_json::nlohmann_json  # synth/rasterizer.h
  PRIVATE_DEPS tinyobjloader::tinyobjloader_double ${CITYGML_LIBRARY}
               ${OpenCV_LIBS})
target_include_directories(skysweep_change PRIVATE ${CITYGML_INCLUDE_DIR})

skysweep_add_test(change_test
  SOURCES city_model_test.cc change_test.cc registration_test.cc
  DEPS skysweep::change skysweep::synth skysweep::io nlohmann_json::nlohmann_json
  LABELS unit)
