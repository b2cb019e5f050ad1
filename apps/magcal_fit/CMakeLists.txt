add_executable(magcal_fit main.cc output.cc exports.cc)
target_link_libraries(magcal_fit PRIVATE magcal::magcal CLI11::CLI11 magcal_apps_common)
install(TARGETS magcal_fit RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
