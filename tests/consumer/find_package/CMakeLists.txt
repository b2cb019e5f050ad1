# A program outside magcal, built against an installed tree (see ../run_consumer.cmake).
cmake_minimum_required(VERSION 3.25)
project(magcal_consumer_find_package LANGUAGES CXX)

# EXACT exercises magcalConfigVersion.cmake; the driver passes the version it installed.
find_package(magcal ${EXPECTED_VERSION} EXACT CONFIG REQUIRED)

add_executable(consumer ../main.cc)
target_link_libraries(consumer PRIVATE magcal::magcal)

# magcal::calibration must bring Eigen and nothing else (no libmagcal, no Ceres).
get_target_property(calibration_links magcal::calibration INTERFACE_LINK_LIBRARIES)
if(NOT calibration_links STREQUAL "Eigen3::Eigen")
  message(FATAL_ERROR "magcal::calibration links '${calibration_links}', expected Eigen3::Eigen only")
endif()
add_executable(calibration_only ../calibration_only.cc)
target_link_libraries(calibration_only PRIVATE magcal::calibration)
