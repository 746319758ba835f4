# Shared compile settings and helpers for skysweep targets.

add_library(skysweep_compile_options INTERFACE)
target_compile_options(skysweep_compile_options INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Wno-sign-compare>)
if(SKYSWEEP_WERROR)
  target_compile_options(skysweep_compile_options INTERFACE $<$<COMPILE_LANGUAGE:CXX>:-Werror>)
endif()
if(SKYSWEEP_SANITIZE)
  target_compile_options(skysweep_compile_options INTERFACE
    -fsanitize=${SKYSWEEP_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(skysweep_compile_options INTERFACE -fsanitize=${SKYSWEEP_SANITIZE})
endif()

if(SKYSWEEP_BUILD_FUZZERS)
  # Coverage instrumentation for libFuzzer in every skysweep object; the driver is linked only
  # into the fuzz targets (fuzz/CMakeLists.txt).
  target_compile_options(skysweep_compile_options INTERFACE
    -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer -g)
  target_link_options(skysweep_compile_options INTERFACE -fsanitize=address,undefined)
endif()

# skysweep_add_library(NAME SOURCES ... DEPS ...)
#   Module library skysweep_<NAME>, public headers under include/skysweep/<NAME>/.
#   Installed and exported as skysweep::<NAME> (cmake --install; find_package(skysweep)). Only
#   include/ is part of the interface; the module's own folder src/<module> (its private headers)
#   is visible to the module itself and to its tests and benchmarks, no other module's.
function(skysweep_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(skysweep_${name} ${ARG_SOURCES})
  add_library(skysweep::${name} ALIAS skysweep_${name})
  set_target_properties(skysweep_${name} PROPERTIES EXPORT_NAME ${name})
  target_include_directories(skysweep_${name}
    PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(skysweep_${name} PUBLIC ${ARG_DEPS}
    PRIVATE $<BUILD_INTERFACE:skysweep_compile_options> ${ARG_PRIVATE_DEPS})
  install(TARGETS skysweep_${name} EXPORT skysweepTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endfunction()

# skysweep_add_test(NAME SOURCES ... DEPS ... LABELS unit|data|slow|gpu [TIMEOUT s])
function(skysweep_add_test name)
  if(NOT SKYSWEEP_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  # The test's own module and the helpers shared by tests (src/testing).
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
    ${PROJECT_SOURCE_DIR}/src/testing)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} skysweep_compile_options GTest::gtest GTest::gtest_main GTest::gmock)
  target_compile_definitions(${name} PRIVATE
    SKYSWEEP_SHARED_DATA_DIR="${SKYSWEEP_SHARED_DATA_DIR}"
    SKYSWEEP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SKYSWEEP_BINARY_DIR="${PROJECT_BINARY_DIR}")
  add_test(NAME ${name} COMMAND ${name})
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  if(SKYSWEEP_SANITIZE)
    # Sanitized code runs several times slower; the timeouts guard against hangs, not speed.
    math(EXPR ARG_TIMEOUT "${ARG_TIMEOUT} * 6")
  endif()
  set_tests_properties(${name} PROPERTIES LABELS "${ARG_LABELS}" TIMEOUT ${ARG_TIMEOUT}
    WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
endfunction()

# skysweep_add_benchmark(NAME SOURCES ... DEPS ... [INCLUDES dir ...])
function(skysweep_add_benchmark name)
  if(NOT SKYSWEEP_BUILD_BENCHMARKS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;INCLUDES" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${ARG_INCLUDES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} skysweep_compile_options benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE SKYSWEEP_SHARED_DATA_DIR="${SKYSWEEP_SHARED_DATA_DIR}")
endfunction()
