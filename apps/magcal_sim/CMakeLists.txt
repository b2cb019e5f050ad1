# --pty: faults.cc names the faults, device_model.cc makes the bytes the device sends,
# pty_port.cc is the pty and its waits, pty_device.cc schedules them, and
# device_calibration.cc answers the on-device calibration's commands with the firmware's
# own run (magcal_firmware_host, cmake/MagcalFirmwareHost.cmake). scenario_flags.cc:
# the flags of the smooth trajectories, the model-error scenarios and the inertial sensors.
add_executable(magcal_sim main.cc scenario_flags.cc faults.cc device_model.cc pty_port.cc
               pty_device.cc device_calibration.cc)
target_link_libraries(magcal_sim PRIVATE magcal_firmware_host)
target_link_libraries(magcal_sim PRIVATE util)  # openpty
target_link_libraries(magcal_sim PRIVATE magcal::magcal CLI11::CLI11 magcal_apps_common)
install(TARGETS magcal_sim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
