# The reading side, the monitor and the port are a library so that tests can drive
# the pieces directly; main.cc parses flags and runs the three steps, summary.cc
# reports the end of the session.
add_library(magcal_log_core STATIC logger.cc monitor.cc serial_port.cc status_words.cc
            hint_words.cc calibration_output.cc device_fit.cc)
target_sources(magcal_log_core PRIVATE csv_writer.cc inertial.cc reconnect.cc)
target_include_directories(magcal_log_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(magcal_log_core PUBLIC magcal::magcal magcal_apps_common)
target_compile_options(magcal_log_core PRIVATE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic>)

# --web: the live view's server (cpp-httplib, Debian's libcpp-httplib-dev, a shared
# library built with its SSL and compression options: its pkg-config flags must be
# used) and the page in web/, compiled in as byte arrays.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CPP_HTTPLIB IMPORTED_TARGET cpp-httplib)
if(NOT CPP_HTTPLIB_FOUND)
  message(FATAL_ERROR "magcal_log needs cpp-httplib: apt-get install libcpp-httplib-dev "
                      "(scripts/lib/common.sh lists every package)")
endif()
set(web_files web/index.html web/app.js web/style.css web/favicon.svg)
list(TRANSFORM web_files PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cc
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/web_assets.cc
          "-DFILES=${web_files}" -P ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
  DEPENDS ${web_files} ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
  COMMENT "Embedding magcal_log's web page"
  VERBATIM)
add_library(magcal_log_web STATIC web_server.cc web_json.cc
            ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cc)
target_link_libraries(magcal_log_web PUBLIC magcal_log_core
                      PRIVATE PkgConfig::CPP_HTTPLIB nlohmann_json::nlohmann_json)
target_compile_options(magcal_log_web PRIVATE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic>)

add_executable(magcal_log main.cc summary.cc)
target_link_libraries(magcal_log PRIVATE magcal_log_core magcal_log_web
                      nlohmann_json::nlohmann_json)
target_compile_options(magcal_log PRIVATE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic>)
install(TARGETS magcal_log RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
