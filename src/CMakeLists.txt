# The magcal library. Public headers in include/magcal; everything here is
# magcal::internal. Eigen is PUBLIC (calibration.h uses it); Ceres is PRIVATE.

# Header-only target for code that only applies a calibration: Eigen, nothing else.
add_library(magcal_calibration INTERFACE)
add_library(magcal::calibration ALIAS magcal_calibration)
target_include_directories(magcal_calibration INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(magcal_calibration INTERFACE Eigen3::Eigen)
target_compile_features(magcal_calibration INTERFACE cxx_std_17)
set_target_properties(magcal_calibration PROPERTIES EXPORT_NAME calibration)

# The serial line protocol: a C99 target of its own, which the firmware links too.
add_subdirectory(protocol)
set_target_properties(magcal_protocol PROPERTIES POSITION_INDEPENDENT_CODE ON)

configure_file(version.h.in ${PROJECT_BINARY_DIR}/include/magcal/version.h @ONLY)

add_library(magcal
  compare.cc
  simulate.cc
  trajectory.cc
  field_model.cc
  algebraic_fit.cc
  ellipsoid.cc
  fit.cc
  fit_options.cc
  fit_summary.cc
  model_selection.cc
  nonlinearity_guard.cc
  acceptance.cc
  saturation.cc
  printf_string.cc
  json.cc
  save_calibration.cc
  atomic_file.cc
  read.cc
  reader.cc
  reader_layout.cc
  accel_merge.cc
  sensor_guess.cc
  line_reader.cc
  fields.cc
  column_names.cc
  subsample.cc
  refine.cc
  gravity_choice.cc
  gravity_covariance.cc
  gravity_heading.cc
  gravity_fit.cc
  gravity_fit_cost.cc
  aided_start.cc
  gyro_pairs.cc
  gyro_fit_cost.cc
  gyro_fit.cc
  gyro_choice.cc
  robust_statistics.cc
  apply.cc
  export.cc
  plot.cc
  coverage.cc
  uncertainty.cc
  solver_logging.cc
  direction_balance.cc
  residual_structure.cc
  heading_error.cc
  heading_setup.cc
  version.cc
)
add_library(magcal::magcal ALIAS magcal)
target_include_directories(magcal
  PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE
    ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(magcal
  PUBLIC Eigen3::Eigen magcal::protocol
  PRIVATE Ceres::ceres nlohmann_json::nlohmann_json)
target_compile_features(magcal PUBLIC cxx_std_17)
# quiet_solver_logging() sets glog's level: glog comes with Ceres (Ceres::ceres links
# glog::glog), unless Ceres was built with its miniglog, which has no level to set.
if(TARGET glog::glog)
  target_compile_definitions(magcal PRIVATE MAGCAL_HAVE_GLOG=1)
endif()
target_compile_options(magcal PRIVATE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic>)
set_target_properties(magcal PROPERTIES
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}
  POSITION_INDEPENDENT_CODE ON)
