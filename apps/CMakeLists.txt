# Each app is a thin layer over the library: flags (CLI11), library calls, exit code.
# What the apps share (common/): the exit codes and messages (cli.h), the files they write
# (output_file.h), the stop signals (stop_signals.h), flag parsers and text helpers.
find_package(Threads REQUIRED)
add_library(magcal_apps_common STATIC
  common/cli.cc common/output_file.cc common/stop_signals.cc common/text.cc)
target_include_directories(magcal_apps_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
# The atomic writer is the library's own (src/atomic_file.h, behind save_calibration()):
# one rule for the library and the apps.
target_include_directories(magcal_apps_common PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(magcal_apps_common PUBLIC magcal::magcal CLI11::CLI11
                      Threads::Threads)
target_compile_features(magcal_apps_common PUBLIC cxx_std_17)
target_compile_options(magcal_apps_common PRIVATE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic>)

foreach(app IN ITEMS magcal_fit magcal_log magcal_sim)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${app}/CMakeLists.txt)
    add_subdirectory(${app})
  endif()
endforeach()
