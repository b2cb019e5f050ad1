cmake_minimum_required(VERSION 3.25)
project(magcal VERSION 0.1.0
        DESCRIPTION "Hard- and soft-iron calibration of 3-axis magnetometers"
        LANGUAGES C CXX)

# Options default on only when magcal is the top-level project, so that a consumer's
# add_subdirectory(magcal) gets the library alone.
set(magcal_top_level OFF)
if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
  set(magcal_top_level ON)
endif()
option(MAGCAL_BUILD_APPS "Build magcal_fit, magcal_log and magcal_sim" ${magcal_top_level})
option(MAGCAL_BUILD_TESTS "Build the GoogleTest suites" ${magcal_top_level})
option(MAGCAL_BUILD_BENCH "Build the Google Benchmark programs" ${magcal_top_level})
option(MAGCAL_BUILD_EXAMPLES "Build examples/ahrs_heading" ${magcal_top_level})
option(MAGCAL_BUILD_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(MAGCAL_INSTALL "Generate the install and package rules" ${magcal_top_level})
option(MAGCAL_BUILD_PYTHON "Build the Python module where pybind11 and numpy are found" ${magcal_top_level})

if(magcal_top_level AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(GNUInstallDirs)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres 2.0 REQUIRED)
find_package(nlohmann_json 3.9 REQUIRED)

add_subdirectory(src)
if(MAGCAL_BUILD_APPS OR MAGCAL_BUILD_TESTS)
  include(cmake/MagcalFirmwareHost.cmake)  # the firmware's C for the host
endif()

if(MAGCAL_BUILD_APPS)
  find_package(CLI11 2.0 REQUIRED)
  add_subdirectory(apps)
endif()

if(MAGCAL_BUILD_EXAMPLES)
  add_subdirectory(examples/ahrs_heading)
endif()

if(MAGCAL_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

if(MAGCAL_BUILD_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

if(MAGCAL_BUILD_PYTHON)
  add_subdirectory(python)  # after enable_testing(): it adds the pytest suite
endif()

if(MAGCAL_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

if(MAGCAL_INSTALL)
  include(cmake/MagcalInstall.cmake)
endif()
