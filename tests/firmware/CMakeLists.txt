# The host builds of the firmware (magcal_firmware_host, magcal_firmware_fit) are defined
# in cmake/MagcalFirmwareHost.cmake: magcal_sim links them too.
set(firmware_dir ${PROJECT_SOURCE_DIR}/firmware)

magcal_add_test(firmware_mpu9250_test SOURCES mpu9250_test.cc sim_mpu9250.cc
                LIBRARIES magcal_firmware_host LABELS firmware)
magcal_add_test(firmware_streamer_test SOURCES streamer_test.cc sim_mpu9250.cc
                LIBRARIES magcal_firmware_host LABELS firmware)
target_include_directories(firmware_streamer_test PRIVATE ${firmware_dir}/lpc1768)
magcal_add_test(firmware_calibration_test SOURCES calibration_test.cc
                LIBRARIES magcal_firmware_host LABELS firmware)
# The flash store, on a simulated flash with the IAP's rules (iap.h for its status codes).
magcal_add_test(firmware_calstore_test SOURCES calstore_test.cc
                LIBRARIES magcal_firmware_host LABELS firmware)
target_include_directories(firmware_calstore_test PRIVATE ${firmware_dir}/lpc1768)
add_library(magcal_magfit_scenarios STATIC magfit_scenarios.cc)
target_link_libraries(magcal_magfit_scenarios PUBLIC magcal::magcal magcal_firmware_fit)
magcal_add_test(firmware_magfit_test SOURCES magfit_test.cc
                LIBRARIES magcal_magfit_scenarios LABELS firmware)
magcal_add_test(firmware_magfit_math_test SOURCES magfit_math_test.cc
                LIBRARIES magcal_firmware_fit LABELS firmware)

# The same fit cross-built for a Cortex-M3 and run under QEMU's mps2-an385 (label qemu):
# the firmware project is configured with the arm-none-eabi toolchain as an external
# project. scripts/lib/common.sh installs qemu-system-arm and the toolchain for CI.
find_program(MAGCAL_QEMU_SYSTEM_ARM qemu-system-arm)
find_program(MAGCAL_ARM_NONE_EABI_GCC arm-none-eabi-gcc)
if(MAGCAL_QEMU_SYSTEM_ARM AND MAGCAL_ARM_NONE_EABI_GCC)
  include(ExternalProject)
  set(cross_dir ${CMAKE_CURRENT_BINARY_DIR}/cross)
  set(cross_launcher "")
  if(CMAKE_C_COMPILER_LAUNCHER)
    set(cross_launcher -DCMAKE_C_COMPILER_LAUNCHER=${CMAKE_C_COMPILER_LAUNCHER})
  endif()
  ExternalProject_Add(magcal_firmware_cross
    SOURCE_DIR ${firmware_dir}
    BINARY_DIR ${cross_dir}
    CMAKE_ARGS -DCMAKE_TOOLCHAIN_FILE=${firmware_dir}/cmake/arm-none-eabi.cmake
               -DCMAKE_BUILD_TYPE=MinSizeRel -DMAGCAL_FIRMWARE_WERROR=ON ${cross_launcher}
    BUILD_COMMAND ${CMAKE_COMMAND} --build ${cross_dir} --target magfit_qemu
    BUILD_ALWAYS ON
    INSTALL_COMMAND ""
    BUILD_BYPRODUCTS ${cross_dir}/qemu/magfit_qemu.elf)
  file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/qemu_work)
  magcal_add_test(firmware_magfit_qemu_test SOURCES magfit_qemu_test.cc
                  LIBRARIES magcal_magfit_scenarios LABELS qemu)
  add_dependencies(firmware_magfit_qemu_test magcal_firmware_cross)
  target_include_directories(firmware_magfit_qemu_test PRIVATE ${firmware_dir}/qemu)
  target_compile_definitions(firmware_magfit_qemu_test PRIVATE
    MAGCAL_QEMU="${MAGCAL_QEMU_SYSTEM_ARM}"
    MAGCAL_QEMU_ELF="${cross_dir}/qemu/magfit_qemu.elf"
    MAGCAL_QEMU_WORK_DIR="${CMAKE_CURRENT_BINARY_DIR}/qemu_work")
else()
  message(STATUS "qemu-system-arm or arm-none-eabi-gcc not found: the QEMU test of the "
                 "on-device fit is not built (scripts/test installs both)")
endif()

# The firmware's build commands as README.md and docs/firmware.md write them, extracted
# from the markdown and run literally from (a copy of) the repository's root, so that the
# documented commands cannot drift from what works. Label firmware; skips (77) without
# arm-none-eabi-gcc except under CI=true.
if(Python3_Interpreter_FOUND)
  add_test(NAME firmware_doc_commands
           COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/doc_commands_test.py
                   --repo ${PROJECT_SOURCE_DIR}
                   --work ${CMAKE_CURRENT_BINARY_DIR}/doc_commands)
  set_tests_properties(firmware_doc_commands PROPERTIES
                       LABELS firmware SKIP_RETURN_CODE 77 TIMEOUT 300)
endif()
