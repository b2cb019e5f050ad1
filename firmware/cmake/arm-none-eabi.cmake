# CMake toolchain file for bare-metal Cortex-M3 (LPC1768) with Debian's gcc-arm-none-eabi
# and libnewlib-arm-none-eabi:
#   cmake -S firmware -B build/firmware -DCMAKE_TOOLCHAIN_FILE=firmware/cmake/arm-none-eabi.cmake
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

set(MAGCAL_ARM_PREFIX arm-none-eabi- CACHE STRING "Cross tool prefix")
find_program(CMAKE_C_COMPILER ${MAGCAL_ARM_PREFIX}gcc REQUIRED)
find_program(CMAKE_OBJCOPY ${MAGCAL_ARM_PREFIX}objcopy REQUIRED)
find_program(CMAKE_SIZE ${MAGCAL_ARM_PREFIX}size REQUIRED)
set(CMAKE_ASM_COMPILER ${CMAKE_C_COMPILER})

# No OS to link a test executable against: try_compile builds a static library.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(CMAKE_C_FLAGS_INIT "-mcpu=cortex-m3 -mthumb -ffunction-sections -fdata-sections")
set(CMAKE_EXE_LINKER_FLAGS_INIT "-mcpu=cortex-m3 -mthumb --specs=nano.specs -nostartfiles -Wl,--gc-sections")

set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
