# End-to-end benchmarks (Google Benchmark). bench/run_benchmarks.sh BUILD_DIR runs them.
skysweep_add_benchmark(depth_benchmark
  SOURCES depth_benchmark.cc
  DEPS skysweep::depth skysweep::io opencv_calib3d opencv_imgproc)
