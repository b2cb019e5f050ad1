# A program outside magcal that builds magcal from source with add_subdirectory.
cmake_minimum_required(VERSION 3.25)
project(magcal_consumer_add_subdirectory LANGUAGES C CXX)

add_subdirectory(${MAGCAL_SOURCE_DIR} magcal)

# Not the top-level project: magcal must not build its tests, apps or install rules here.
foreach(option IN ITEMS MAGCAL_BUILD_TESTS MAGCAL_BUILD_APPS MAGCAL_BUILD_BENCH MAGCAL_INSTALL)
  if(${option})
    message(FATAL_ERROR "${option} is ON in a consumer's add_subdirectory(magcal)")
  endif()
endforeach()

add_executable(consumer ../main.cc)
target_link_libraries(consumer PRIVATE magcal::magcal)
add_executable(calibration_only ../calibration_only.cc)
target_link_libraries(calibration_only PRIVATE magcal::calibration)
