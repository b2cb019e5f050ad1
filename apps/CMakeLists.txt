# Each app is a thin layer over the library: flags (CLI11), library calls, exit code.
# Flag parsing shared by the apps (header-only).
add_library(magcal_apps_common INTERFACE)
target_include_directories(magcal_apps_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/common)

foreach(app IN ITEMS magcal_fit magcal_log magcal_sim)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${app}/CMakeLists.txt)
    add_subdirectory(${app})
  endif()
endforeach()
