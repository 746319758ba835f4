# The `skysweep` Python package: the pybind11 extension skysweep._skysweep plus pure-Python
# modules, assembled in ${PROJECT_BINARY_DIR}/python/skysweep (use PYTHONPATH=build/python) and
# installed into the interpreter's site directory by `cmake --install`.

set(SKYSWEEP_PYTHON_DIR "${PROJECT_BINARY_DIR}/python")
set(SKYSWEEP_PYTHON_PACKAGE_DIR "${SKYSWEEP_PYTHON_DIR}/skysweep")

pybind11_add_module(skysweep_python MODULE
  src/module.cc
  src/convert.cc
  src/bind_core.cc
  src/bind_io.cc
  src/bind_depth.cc
  src/bind_detect.cc
  src/bind_synth.cc
  src/bind_pipeline.cc)
target_link_libraries(skysweep_python PRIVATE skysweep::core skysweep::io skysweep::depth
  skysweep::synth skysweep::pipeline nlohmann_json::nlohmann_json skysweep_compile_options)
target_compile_definitions(skysweep_python PRIVATE SKYSWEEP_VERSION="${PROJECT_VERSION}")
# The detector comes from the LibTorch module (src/pipeline/torch_module.h), loaded when a
# Detector is made or a run uses it: `import skysweep` does not load LibTorch.
target_link_libraries(skysweep_python PRIVATE skysweep::detect_core)
target_include_directories(skysweep_python PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
if(SKYSWEEP_WITH_TORCH)
  target_compile_definitions(skysweep_python PRIVATE SKYSWEEP_HAVE_TORCH=1)
  add_dependencies(skysweep_python skysweep_torch)
endif()
set_target_properties(skysweep_python PROPERTIES
  OUTPUT_NAME _skysweep
  LIBRARY_OUTPUT_DIRECTORY "${SKYSWEEP_PYTHON_PACKAGE_DIR}")

# Pure-Python sources, copied next to the extension (re-copied when they change).
set(SKYSWEEP_PYTHON_SOURCES
  skysweep/__init__.py
  skysweep/distributed/__init__.py
  skysweep/distributed/__main__.py
  skysweep/distributed/progress.py)
foreach(f IN LISTS SKYSWEEP_PYTHON_SOURCES)
  configure_file(${f} "${SKYSWEEP_PYTHON_DIR}/${f}" COPYONLY)
endforeach()

# Site directory of the interpreter, relative to CMAKE_INSTALL_PREFIX: Debian's interpreters read
# PREFIX/lib/python3.X/dist-packages (e.g. /usr/local/...), others PREFIX/lib/python3.X/site-packages.
if(NOT SKYSWEEP_PYTHON_INSTALL_DIR)
  execute_process(
    COMMAND ${Python3_EXECUTABLE} -c
      "import sys, sysconfig; d = 'dist-packages' if 'dist-packages' in sysconfig.get_path('platlib') else 'site-packages'; print(f'lib/python{sys.version_info[0]}.{sys.version_info[1]}/{d}')"
    OUTPUT_VARIABLE SKYSWEEP_PYTHON_INSTALL_DIR OUTPUT_STRIP_TRAILING_WHITESPACE)
endif()
install(TARGETS skysweep_python LIBRARY DESTINATION "${SKYSWEEP_PYTHON_INSTALL_DIR}/skysweep")
install(DIRECTORY "${SKYSWEEP_PYTHON_PACKAGE_DIR}/" DESTINATION "${SKYSWEEP_PYTHON_INSTALL_DIR}/skysweep"
  FILES_MATCHING PATTERN "*.py" PATTERN "__pycache__" EXCLUDE)

# pytest suites (test_api: the bindings; test_distributed: the Dask runner on a LocalCluster).
if(SKYSWEEP_BUILD_TESTS)
  foreach(suite api distributed)
    add_test(NAME python_${suite}_test
      COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
              ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_${suite}.py)
    set_tests_properties(python_${suite}_test PROPERTIES
      ENVIRONMENT "PYTHONPATH=${SKYSWEEP_PYTHON_DIR};SKYSWEEP_BINARY=$<TARGET_FILE:skysweep>;SKYSWEEP_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
      WORKING_DIRECTORY ${PROJECT_BINARY_DIR}
      TIMEOUT 300)  # minutes above their time on a loaded 2-core host: a hang fails fast
  endforeach()
  set_tests_properties(python_api_test PROPERTIES LABELS unit)
  set_tests_properties(python_distributed_test PROPERTIES LABELS slow)
endif()
