# Host builds of the firmware's hardware-independent parts: the sensor driver, the
# streamer, the on-device calibration run and flash store (magcal_firmware_host), and the
# fit (magcal_firmware_fit). tests/firmware tests them against simulated hardware and the
# library; magcal_sim's simulated device runs the on-device calibration with them. The
# line formatter is the library's own protocol target (src/protocol/), magcal::protocol.
set(magcal_firmware_dir ${PROJECT_SOURCE_DIR}/firmware)
add_library(magcal_firmware_host STATIC
  ${magcal_firmware_dir}/sensors/i2c_bus.c
  ${magcal_firmware_dir}/sensors/mpu9250.c
  ${magcal_firmware_dir}/app/calibration.c
  ${magcal_firmware_dir}/app/calibration_data.c
  ${magcal_firmware_dir}/app/calrun.c
  ${magcal_firmware_dir}/app/calstore.c
  ${magcal_firmware_dir}/app/streamer.c
  ${magcal_firmware_dir}/app/text.c)
target_include_directories(magcal_firmware_host PUBLIC
  ${magcal_firmware_dir}/sensors ${magcal_firmware_dir}/app)
target_link_libraries(magcal_firmware_host PUBLIC magcal::protocol magcal_firmware_fit)
set_target_properties(magcal_firmware_host PROPERTIES
  C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(magcal_firmware_host PRIVATE
  $<$<C_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wshadow -Wdouble-promotion>)

# The on-device fit (firmware/fit), built for the host from the same C as the Cortex-M3
# image. -ffp-contract=off on both: no fused multiply-add, so that the two builds
# round alike (firmware/fit/magfit_math.h).
add_library(magcal_firmware_fit STATIC
  ${magcal_firmware_dir}/fit/magfit.c
  ${magcal_firmware_dir}/fit/magfit_cells.c
  ${magcal_firmware_dir}/fit/magfit_math.c
  ${magcal_firmware_dir}/fit/magfit_model.c
  ${magcal_firmware_dir}/fit/magfit_refine.c
  ${magcal_firmware_dir}/fit/magfit_solve.c)
target_include_directories(magcal_firmware_fit PUBLIC
  ${magcal_firmware_dir}/fit ${magcal_firmware_dir}/app)
set_target_properties(magcal_firmware_fit PROPERTIES
  C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(magcal_firmware_fit PRIVATE -ffp-contract=off
  $<$<C_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wshadow -Wdouble-promotion>)
target_link_libraries(magcal_firmware_fit PUBLIC m)

