# Host builds of the firmware's hardware-independent parts: the sensor driver, the
# streamer, the on-device calibration run and flash store (magcal_firmware_host), and the
# fit (magcal_firmware_fit). tests/firmware tests them against simulated hardware and the
# library; magcal_sim's simulated device runs the on-device calibration with them. The
# line formatter is the library's own protocol target (src/protocol/), magcal::protocol.
set(magcal_firmware_dir ${PROJECT_SOURCE_DIR}/firmware)
# magcal_firmware_c_library(NAME SOURCE...): a static library of the firmware's C
# (sources relative to firmware/), in C11 with its warnings.
function(magcal_firmware_c_library name)
  set(sources ${ARGN})
  list(TRANSFORM sources PREPEND ${magcal_firmware_dir}/)
  add_library(${name} STATIC ${sources})
  set_target_properties(${name} PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
  target_compile_options(${name} PRIVATE
    $<$<C_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wshadow -Wdouble-promotion>)
endfunction()

magcal_firmware_c_library(magcal_firmware_host sensors/i2c_bus.c sensors/mpu9250.c
  app/calibration.c app/calibration_data.c app/calrun.c app/calstore.c app/streamer.c
  app/text.c)
target_include_directories(magcal_firmware_host PUBLIC
  ${magcal_firmware_dir}/sensors ${magcal_firmware_dir}/app)
target_link_libraries(magcal_firmware_host PUBLIC magcal::protocol magcal_firmware_fit)

# The on-device fit (firmware/fit), built for the host from the same C as the Cortex-M3
# image. -ffp-contract=off on both: no fused multiply-add, so that the two builds
# round alike (firmware/fit/magfit_math.h).
magcal_firmware_c_library(magcal_firmware_fit fit/magfit.c fit/magfit_cells.c
  fit/magfit_math.c fit/magfit_model.c fit/magfit_refine.c fit/magfit_solve.c)
target_include_directories(magcal_firmware_fit PUBLIC
  ${magcal_firmware_dir}/fit ${magcal_firmware_dir}/app)
target_compile_options(magcal_firmware_fit PRIVATE -ffp-contract=off)
target_link_libraries(magcal_firmware_fit PUBLIC m)
