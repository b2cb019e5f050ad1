# Driver for the consumer tests (cmake -P). See tests/consumer/CMakeLists.txt.
# Fails with FATAL_ERROR, naming the step, when any step fails.
cmake_minimum_required(VERSION 3.25)

function(run_step what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "consumer ${MODE}: ${what} failed (${rc})\n${out}\n${err}")
  endif()
  message(STATUS "consumer ${MODE}: ${what}: ok")
  set(step_output "${out}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}")
if(NOT BUILD_TYPE)
  set(BUILD_TYPE Release)
endif()

set(configure_common
  -G "${GENERATOR}"
  -DCMAKE_BUILD_TYPE=${BUILD_TYPE}
  -DCMAKE_C_COMPILER=${C_COMPILER}
  -DCMAKE_CXX_COMPILER=${CXX_COMPILER}
  "-DCMAKE_C_FLAGS=${C_FLAGS}"
  "-DCMAKE_CXX_FLAGS=${CXX_FLAGS}"
  "-DCMAKE_EXE_LINKER_FLAGS=${EXE_LINKER_FLAGS}"
  "-DCMAKE_SHARED_LINKER_FLAGS=${SHARED_LINKER_FLAGS}"
  -DCMAKE_FIND_PACKAGE_NO_PACKAGE_REGISTRY=ON)
if(COMPILER_LAUNCHER)
  list(APPEND configure_common -DCMAKE_C_COMPILER_LAUNCHER=${COMPILER_LAUNCHER}
       -DCMAKE_CXX_COMPILER_LAUNCHER=${COMPILER_LAUNCHER})
endif()

file(STRINGS "${MAGCAL_BINARY_DIR}/include/magcal/version.h" version_line
     REGEX "define MAGCAL_VERSION_STRING")
string(REGEX MATCH "[0-9]+\\.[0-9]+\\.[0-9]+" magcal_version "${version_line}")
list(APPEND configure_common -DEXPECTED_VERSION=${magcal_version})
set(configure_args -S "${CONSUMER_SOURCE_DIR}" -B "${WORK_DIR}/build" ${configure_common})

if(MODE STREQUAL "find_package")
  set(prefix "${WORK_DIR}/prefix")
  run_step("cmake --install" ${CMAKE_COMMAND} --install "${MAGCAL_BINARY_DIR}"
           --prefix "${prefix}" --config ${BUILD_TYPE})
  run_step("configure" ${CMAKE_COMMAND} ${configure_args} "-DCMAKE_PREFIX_PATH=${prefix}")
  # The package must come from the installed tree, not from the build tree.
  file(STRINGS "${WORK_DIR}/build/CMakeCache.txt" magcal_dir REGEX "^magcal_DIR:")
  file(REAL_PATH "${prefix}" real_prefix)
  string(FIND "${magcal_dir}" "${real_prefix}/" at)
  if(at EQUAL -1)
    string(FIND "${magcal_dir}" "${prefix}/" at)
  endif()
  if(at EQUAL -1)
    message(FATAL_ERROR "consumer find_package: magcal found outside ${prefix}: ${magcal_dir}")
  endif()
elseif(MODE STREQUAL "add_subdirectory")
  run_step("configure" ${CMAKE_COMMAND} ${configure_args}
           "-DMAGCAL_SOURCE_DIR=${MAGCAL_SOURCE_DIR}")
else()
  message(FATAL_ERROR "run_consumer.cmake: unknown MODE '${MODE}'")
endif()

run_step("build" ${CMAKE_COMMAND} --build "${WORK_DIR}/build" --config ${BUILD_TYPE} -j 2)
run_step("run consumer" "${WORK_DIR}/build/consumer")
message(STATUS "${step_output}")
run_step("run calibration_only" "${WORK_DIR}/build/calibration_only")

if(MODE STREQUAL "find_package")
  # magcal.pc: the flags point into the installed tree, and a program that only applies a
  # calibration compiles with them.
  find_program(PKG_CONFIG pkg-config)
  if(NOT PKG_CONFIG)
    message(FATAL_ERROR "consumer find_package: pkg-config not found (Debian: pkg-config)")
  endif()
  file(GLOB_RECURSE pc_files "${prefix}/*/magcal.pc")
  list(LENGTH pc_files n)
  if(NOT n EQUAL 1)
    message(FATAL_ERROR "consumer find_package: expected one magcal.pc under ${prefix}, found '${pc_files}'")
  endif()
  get_filename_component(pc_dir "${pc_files}" DIRECTORY)
  set(ENV{PKG_CONFIG_PATH} "${pc_dir}")
  run_step("pkg-config --modversion" ${PKG_CONFIG} --modversion magcal)
  string(STRIP "${step_output}" pc_version)
  if(NOT pc_version STREQUAL magcal_version)
    message(FATAL_ERROR "consumer find_package: magcal.pc version ${pc_version} != ${magcal_version}")
  endif()
  run_step("pkg-config --cflags" ${PKG_CONFIG} --cflags magcal)
  string(STRIP "${step_output}" cflags)
  separate_arguments(cflags UNIX_COMMAND "${cflags}")
  run_step("pkg-config --libs" ${PKG_CONFIG} --libs magcal)
  if(NOT step_output MATCHES "-lmagcal")
    message(FATAL_ERROR "consumer find_package: pkg-config --libs lacks -lmagcal: ${step_output}")
  endif()
  separate_arguments(cxx_flags UNIX_COMMAND "${CXX_FLAGS}")
  separate_arguments(linker_flags UNIX_COMMAND "${EXE_LINKER_FLAGS}")
  run_step("compile calibration_only with pkg-config --cflags" ${CXX_COMPILER} -std=c++17
           ${cxx_flags} ${cflags} -c "${CONSUMER_SOURCE_DIR}/../calibration_only.cc"
           -o "${WORK_DIR}/pc_calibration_only.o")
  # A static libmagcal needs its private dependencies on the link line: --static.
  run_step("pkg-config --static --libs" ${PKG_CONFIG} --static --libs magcal)
  string(STRIP "${step_output}" static_libs)
  separate_arguments(static_libs UNIX_COMMAND "${static_libs}")
  run_step("build consumer with pkg-config" ${CXX_COMPILER} -std=c++17 ${cxx_flags} ${cflags}
           "${CONSUMER_SOURCE_DIR}/../main.cc" -o "${WORK_DIR}/pc_consumer" ${linker_flags}
           ${static_libs})
  run_step("run consumer built with pkg-config" "${WORK_DIR}/pc_consumer")
endif()

if(MODE STREQUAL "find_package")
  # examples/ahrs_heading is an outside program too: standalone, against the installed tree.
  run_step("configure examples/ahrs_heading" ${CMAKE_COMMAND} -S "${EXAMPLE_SOURCE_DIR}"
           -B "${WORK_DIR}/example" ${configure_common}
           "-DCMAKE_PREFIX_PATH=${prefix}")
  run_step("build examples/ahrs_heading" ${CMAKE_COMMAND} --build "${WORK_DIR}/example"
           --config ${BUILD_TYPE} -j 2)
  file(MAKE_DIRECTORY "${WORK_DIR}/sim")
  run_step("ahrs_heading --simulate" "${WORK_DIR}/example/ahrs_heading" --simulate
           "${WORK_DIR}/sim")
  run_step("ahrs_heading with the true calibration" "${WORK_DIR}/example/ahrs_heading"
           "${WORK_DIR}/sim/imu_log.csv" "${WORK_DIR}/sim/truth.json" --mag-frame ak8963)
  message(STATUS "${step_output}")
endif()
