# module synth: procedural towns, software renderer, synthetic data set modes.
skysweep_add_library(synth
  SOURCES town.cc materials.cc render.cc synth.cc synth_job.cc town_changes.cc
  DEPS skysweep::core skysweep::io nlohmann_json::nlohmann_json)

skysweep_add_test(synth_test
  SOURCES synth_test.cc
  DEPS skysweep::synth skysweep::io opencv_imgcodecs
  LABELS unit)

skysweep_add_benchmark(synth_benchmark
  SOURCES synth_benchmark.cc
  DEPS skysweep::synth)

skysweep_add_test(synth_flight_test
  SOURCES synth_flight_test.cc
  DEPS skysweep::synth skysweep::io
  LABELS unit
  TIMEOUT 60)
