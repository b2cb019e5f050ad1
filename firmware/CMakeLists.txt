# Bare-metal LPC1768 firmware streaming the MPU-9250's AK8963 magnetometer over the mbed's
# USB serial port. A standalone project for the cross build:
#   cmake -S firmware -B build/firmware -G Ninja \
#         -DCMAKE_TOOLCHAIN_FILE=firmware/cmake/arm-none-eabi.cmake
#   cmake --build build/firmware        # -> magcal_firmware.elf, magcal_firmware.bin
# The hardware-independent parts (sensors/, app/streamer.c, app/calibration*.c) are also
# compiled for the host by tests/firmware/CMakeLists.txt.
cmake_minimum_required(VERSION 3.20)

if(NOT CMAKE_TOOLCHAIN_FILE)
  set(CMAKE_TOOLCHAIN_FILE "${CMAKE_CURRENT_SOURCE_DIR}/cmake/arm-none-eabi.cmake"
      CACHE FILEPATH "Cross toolchain")
elseif(NOT IS_ABSOLUTE "${CMAKE_TOOLCHAIN_FILE}" AND
       NOT EXISTS "${CMAKE_BINARY_DIR}/${CMAKE_TOOLCHAIN_FILE}" AND
       NOT EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${CMAKE_TOOLCHAIN_FILE}")
  # CMake looks for a relative toolchain file in the build directory, then in the source
  # directory (firmware/), not where cmake was run: the command above, from the
  # repository's root, would fail with "Could not find toolchain file". A relative path
  # found in neither is taken from the working directory: giving an untyped cache entry
  # (-DCMAKE_TOOLCHAIN_FILE=...) the FILEPATH type makes it absolute from there.
  set(CMAKE_TOOLCHAIN_FILE "${CMAKE_TOOLCHAIN_FILE}" CACHE FILEPATH "Cross toolchain")
endif()

project(magcal_firmware VERSION 0.1.0 LANGUAGES C)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE MinSizeRel CACHE STRING "Build type" FORCE)
endif()

set(MAGCAL_FIRMWARE_CALIBRATION "" CACHE FILEPATH
    "Header from `magcal_fit --format c-header` to compile in; empty: no calibration (the `c` command answers '# no calibration compiled in')")
set(MAGCAL_FIRMWARE_BAUD 115200 CACHE STRING "UART0 baud rate")
option(MAGCAL_FIRMWARE_FRAMED "Start with framed $MAG lines (else plain x,y,z)" ON)
option(MAGCAL_FIRMWARE_WERROR "Treat warnings as errors" OFF)

find_package(Python3 REQUIRED COMPONENTS Interpreter)

# The line protocol is the library's own C99 target (src/protocol/CMakeLists.txt), built
# here with the cross compiler.
set(root "${CMAKE_CURRENT_SOURCE_DIR}/..")
add_subdirectory(${root}/src/protocol ${CMAKE_CURRENT_BINARY_DIR}/protocol)
target_compile_options(magcal_protocol PRIVATE
  $<$<BOOL:${MAGCAL_FIRMWARE_WERROR}>:-Werror>)

add_executable(magcal_firmware
  lpc1768/startup.c
  lpc1768/clock.c
  lpc1768/systick.c
  lpc1768/uart0.c
  lpc1768/i2c2.c
  lpc1768/led.c
  sensors/i2c_bus.c
  sensors/mpu9250.c
  lpc1768/iap.c
  app/calibration.c
  app/calibration_data.c
  app/calrun.c
  app/calstore.c
  app/streamer.c
  app/text.c
  app/main.c
  fit/magfit.c
  fit/magfit_cells.c
  fit/magfit_math.c
  fit/magfit_model.c
  fit/magfit_refine.c
  fit/magfit_solve.c)
set_target_properties(magcal_firmware PROPERTIES SUFFIX ".elf" C_STANDARD 11
                      C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_include_directories(magcal_firmware PRIVATE lpc1768 sensors app fit)
target_link_libraries(magcal_firmware PRIVATE magcal::protocol)
# -ffp-contract=off: the fit rounds as its host build and its QEMU build do.
target_compile_options(magcal_firmware PRIVATE -Wall -Wextra -Wshadow -Wdouble-promotion
  -ffp-contract=off $<$<BOOL:${MAGCAL_FIRMWARE_WERROR}>:-Werror>)
target_link_libraries(magcal_firmware PRIVATE m)

set(framed 0)
if(MAGCAL_FIRMWARE_FRAMED)
  set(framed 1)
endif()
target_compile_definitions(magcal_firmware PRIVATE
  MAGCAL_FIRMWARE_BAUD=${MAGCAL_FIRMWARE_BAUD}u MAGCAL_FIRMWARE_FRAMED=${framed})
if(MAGCAL_FIRMWARE_CALIBRATION)
  get_filename_component(calibration "${MAGCAL_FIRMWARE_CALIBRATION}" ABSOLUTE)
  if(NOT EXISTS "${calibration}")
    message(FATAL_ERROR "MAGCAL_FIRMWARE_CALIBRATION: ${calibration} does not exist")
  endif()
  target_compile_definitions(magcal_firmware PRIVATE
    "MAGCAL_FIRMWARE_CALIBRATION_HEADER=\"${calibration}\"" MAGCAL_FIRMWARE_CALIBRATED=1)
  set_property(SOURCE app/calibration_data.c APPEND PROPERTY OBJECT_DEPENDS "${calibration}")
endif()

set(linker_script "${CMAKE_CURRENT_SOURCE_DIR}/lpc1768/lpc1768.ld")
target_link_options(magcal_firmware PRIVATE -T${linker_script}
  -Wl,-Map=${CMAKE_CURRENT_BINARY_DIR}/magcal_firmware.map)
set_property(TARGET magcal_firmware APPEND PROPERTY LINK_DEPENDS ${linker_script})

# After linking: set the boot ROM checksum in the ELF, write the .bin the user copies to
# the MBED drive, check it, and print the sizes.
add_custom_command(TARGET magcal_firmware POST_BUILD
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/lpc_checksum.py
          --fix-elf $<TARGET_FILE:magcal_firmware>
  COMMAND ${CMAKE_OBJCOPY} -O binary $<TARGET_FILE:magcal_firmware>
          ${CMAKE_CURRENT_BINARY_DIR}/magcal_firmware.bin
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/lpc_checksum.py
          --check ${CMAKE_CURRENT_BINARY_DIR}/magcal_firmware.bin
  COMMAND ${CMAKE_SIZE} $<TARGET_FILE:magcal_firmware>
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/magcal_firmware.bin
  VERBATIM)

# The fit for QEMU's Cortex-M3 board (tests/firmware/magfit_qemu_test.cc).
add_subdirectory(qemu)
