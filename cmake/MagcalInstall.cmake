# Install rules and the CMake package (magcalConfig.cmake, version file, pkg-config).
install(TARGETS magcal magcal_calibration EXPORT magcalTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/magcal
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${PROJECT_BINARY_DIR}/include/magcal/version.h
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/magcal)
