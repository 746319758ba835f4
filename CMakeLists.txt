cmake_minimum_required(VERSION 3.25)
project(skysweep VERSION 0.1.0 LANGUAGES CXX)

# ---------------------------------------------------------------------------
# Options
option(SKYSWEEP_WITH_TORCH "Build the LibTorch building detector (module detect)" ON)
option(SKYSWEEP_WERROR "Treat compiler warnings as errors" OFF)
option(SKYSWEEP_BUILD_TESTS "Build the GoogleTest suites" ON)
option(SKYSWEEP_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
set(SKYSWEEP_SANITIZE "" CACHE STRING "Sanitizer build: address | undefined | thread | address,undefined")
option(SKYSWEEP_BUILD_FUZZERS "Build the libFuzzer targets in fuzz/ (clang, ASan + UBSan, no LibTorch)" OFF)

option(SKYSWEEP_CCACHE "Compile through ccache when it is installed" ON)

if(SKYSWEEP_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  find_program(SKYSWEEP_CCACHE_PROGRAM ccache)
  if(SKYSWEEP_CCACHE_PROGRAM)
    # Paths relative to the checkout, so clones in other folders share the cache.
    set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${PROJECT_SOURCE_DIR}
        CCACHE_NOHASHDIR=1 ${SKYSWEEP_CCACHE_PROGRAM})
  endif()
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(GNUInstallDirs)
if(SKYSWEEP_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "SKYSWEEP_BUILD_FUZZERS needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  if(SKYSWEEP_WITH_TORCH OR SKYSWEEP_SANITIZE)
    message(FATAL_ERROR "SKYSWEEP_BUILD_FUZZERS needs -DSKYSWEEP_WITH_TORCH=OFF and no SKYSWEEP_SANITIZE")
  endif()
endif()
include(SkysweepHelpers)

# ---------------------------------------------------------------------------
# Dependencies (Debian 12 packages; see scripts/install-deps.sh)
find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(pugixml REQUIRED)
find_package(tinyobjloader REQUIRED)  # city models (OBJ)
# City models (CityGML): libcitygml's Debian CMake package lists the -dev files of GDAL, GLU and
# Xerces, which its shared library does not need at link time; the library is found directly.
find_library(CITYGML_LIBRARY NAMES citygml REQUIRED)
find_path(CITYGML_INCLUDE_DIR citygml/citygml.h REQUIRED)
if(SKYSWEEP_WITH_TORCH)
  find_package(Torch REQUIRED)
endif()
# The Python package (python/): on by default when pybind11 (Debian: pybind11-dev) is found.
# Debian's python3-numpy / -dask / -distributed / -pytest belong to the system interpreter: use it
# unless -DPython3_EXECUTABLE names another one.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.10 CONFIG QUIET)
if(pybind11_FOUND AND Python3_FOUND AND NOT SKYSWEEP_BUILD_FUZZERS AND NOT SKYSWEEP_SANITIZE)
  set(SKYSWEEP_PYTHON_DEFAULT ON)
else()
  set(SKYSWEEP_PYTHON_DEFAULT OFF)
endif()
option(SKYSWEEP_BUILD_PYTHON "Build the skysweep Python package (pybind11)" ${SKYSWEEP_PYTHON_DEFAULT})
if(SKYSWEEP_BUILD_PYTHON AND NOT pybind11_FOUND)
  message(FATAL_ERROR "SKYSWEEP_BUILD_PYTHON needs pybind11 2.10 (Debian: pybind11-dev)")
endif()
if(SKYSWEEP_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
endif()
if(SKYSWEEP_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

# Root of ../shared/data, used by `data`-labelled tests (they skip when absent).
set(SKYSWEEP_SHARED_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Directory holding the shared real data sets")

# ---------------------------------------------------------------------------
# Modules: core -> io -> synth | depth | detect -> pipeline -> apps
add_subdirectory(src/core)
add_subdirectory(src/io)
add_subdirectory(src/depth)
add_subdirectory(src/synth)
add_subdirectory(src/change)  # change detection against a city model
add_subdirectory(src/detect)  # detect_core always; the LibTorch parts only with SKYSWEEP_WITH_TORCH
add_subdirectory(src/pipeline)
add_subdirectory(apps)
if(SKYSWEEP_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(SKYSWEEP_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(SKYSWEEP_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()

# ---------------------------------------------------------------------------
# Installation: the `skysweep` program, the module libraries with their public headers, the
# shipped detector, and a CMake package (find_package(skysweep) -> skysweep::core, ::io, ::depth,
# ::synth, ::change, ::detect_core, ::pipeline, and ::detect when built with LibTorch).
include(CMakePackageConfigHelpers)
install(DIRECTORY include/skysweep DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
set(SKYSWEEP_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/skysweep)
install(EXPORT skysweepTargets NAMESPACE skysweep:: DESTINATION ${SKYSWEEP_CMAKE_DIR})
configure_package_config_file(cmake/skysweepConfig.cmake.in
  ${PROJECT_BINARY_DIR}/skysweepConfig.cmake INSTALL_DESTINATION ${SKYSWEEP_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/skysweepConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/skysweepConfig.cmake ${PROJECT_BINARY_DIR}/skysweepConfigVersion.cmake
  DESTINATION ${SKYSWEEP_CMAKE_DIR})
if(SKYSWEEP_BUILD_TESTS)
  # Installs into the build tree, builds examples/consumer against the installed package, runs it.
  add_test(NAME install_consumer_test
    COMMAND ${PROJECT_SOURCE_DIR}/scripts/test-install.sh ${PROJECT_BINARY_DIR}
            ${PROJECT_BINARY_DIR}/install-test)
  set_tests_properties(install_consumer_test PROPERTIES LABELS install TIMEOUT 900)
endif()
