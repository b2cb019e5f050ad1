# magcal_protocol (magcal::protocol): the serial line protocol, include/magcal/protocol.h
# and its sources. C99, no heap, no C library call, so the one target serves both builds:
#   - the library: src/CMakeLists.txt adds this directory and magcal links it PUBLIC;
#   - the LPC1768 firmware, a separate cross-compiled project: firmware/CMakeLists.txt
#     adds this directory with add_subdirectory(<this dir> <binary dir>).
# So this file names no project variable: its paths are relative to itself, and the
# including project sets what only it knows (position-independent code on the host,
# -Werror in the firmware).
include(GNUInstallDirs)
add_library(magcal_protocol STATIC protocol.c calibration_lines.c inertial_lines.c)
add_library(magcal::protocol ALIAS magcal_protocol)
get_filename_component(magcal_protocol_include "${CMAKE_CURRENT_SOURCE_DIR}/../../include"
                       ABSOLUTE)
target_include_directories(magcal_protocol PUBLIC
  $<BUILD_INTERFACE:${magcal_protocol_include}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(magcal_protocol PROPERTIES
  EXPORT_NAME protocol
  C_STANDARD 99
  C_STANDARD_REQUIRED ON
  C_EXTENSIONS OFF)
target_compile_options(magcal_protocol PRIVATE
  $<$<C_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow -Wdouble-promotion>)
