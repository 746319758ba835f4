# A program outside the skysweep tree that uses the installed library through its CMake package:
#   cmake --install build --prefix PREFIX
#   cmake -S examples/consumer -B consumer-build -DCMAKE_PREFIX_PATH=PREFIX && cmake --build consumer-build
cmake_minimum_required(VERSION 3.25)
project(skysweep_consumer LANGUAGES CXX)

find_package(skysweep 0.1 REQUIRED)

add_executable(depth_of_synthetic_flight main.cc)
target_link_libraries(depth_of_synthetic_flight PRIVATE skysweep::depth skysweep::synth)
target_compile_features(depth_of_synthetic_flight PRIVATE cxx_std_20)
