add_executable(magcal_sim main.cc pty_device.cc)
target_link_libraries(magcal_sim PRIVATE util)  # openpty
target_link_libraries(magcal_sim PRIVATE magcal::magcal CLI11::CLI11)
install(TARGETS magcal_sim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
