# The AHRS example end to end (cmake -P): ahrs_heading --simulate, magcal_fit on the
# calibration log, ahrs_heading on the IMU log; then the same on BROAD trial 21 when the
# real data is there. Asserts on the "calibrated" and "raw" rows of its report.
#   -DAHRS=<ahrs_heading> -DFIT=<magcal_fit> -DWORK_DIR=<dir> -DREAL_DATA_DIR=<dir>
cmake_minimum_required(VERSION 3.25)

function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc})\n${out}\n${err}")
  endif()
  message(STATUS "${what}:\n${out}")
  set(output "${out}" PARENT_SCOPE)
endfunction()

# RMS column of the row `name` in ahrs_heading's table.
function(rms_of text name out)
  if(NOT text MATCHES "${name} +([0-9.]+) ")
    message(FATAL_ERROR "no '${name}' row in:\n${text}")
  endif()
  set(${out} "${CMAKE_MATCH_1}" PARENT_SCOPE)
endfunction()

function(expect_less value bound what)
  if(NOT value LESS bound)
    message(FATAL_ERROR "${what}: ${value} deg, expected below ${bound}")
  endif()
endfunction()

file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}")
run("simulate" "${AHRS}" --simulate "${WORK_DIR}")
run("magcal_fit" "${FIT}" "${WORK_DIR}/calibration_log.csv" -o "${WORK_DIR}/cal.json")
run("heading (synthetic)" "${AHRS}" "${WORK_DIR}/imu_log.csv" "${WORK_DIR}/cal.json"
    --mag-frame ak8963)
rms_of("${output}" "calibrated" calibrated)
rms_of("${output}" "raw \\(uncalibrated\\)" raw)
# Floor: the simulator's 0.3 uT noise across a horizontal field of 45.9 cos(60 deg) =
# 22.9 uT is 0.3 / 22.9 rad = 0.75 deg RMS; quantisation (0.15 uT / sqrt(12)) and the
# 0.02 m/s^2 accelerometer noise add about 0.2 deg in quadrature, the fit's own error
# (offset standard error about 0.01 uT) next to nothing. 1.0 deg is that floor plus margin.
expect_less("${calibrated}" 1.0 "synthetic calibrated heading error")
# The thesis's offset (-14, 0.4, -75) uT against a 23 uT horizontal field: uncalibrated
# headings are tens of degrees off. Fails if the calibration were not applied at all.
if(raw LESS 20)
  message(FATAL_ERROR "synthetic raw heading error ${raw} deg: the distortion is missing")
endif()
# The frames matter: left in the AK8963 frame the heading is meaningless.
run("heading (synthetic, wrong frame)" "${AHRS}" "${WORK_DIR}/imu_log.csv"
    "${WORK_DIR}/cal.json" --mag-frame same)
rms_of("${output}" "calibrated" wrong_frame)
if(wrong_frame LESS 20)
  message(FATAL_ERROR "heading in the wrong frame is only ${wrong_frame} deg off")
endif()
# The same calibration with its alignment R = the AK8963 -> accelerometer axes (a version
# 2 file, as the accelerometer-aided fit writes): h = R W (m - b) is already in the
# accelerometer's frame, so without --mag-frame the heading is the one above, and
# --mag-frame ak8963 does not map h a second time.
file(READ "${WORK_DIR}/cal.json" cal_json)
string(JSON aligned_json SET "${cal_json}" format "\"magcal-calibration/2\"")
string(JSON aligned_json SET "${aligned_json}" alignment "[[0,1,0],[1,0,0],[0,0,-1]]")
file(WRITE "${WORK_DIR}/cal_aligned.json" "${aligned_json}")
foreach(frame same ak8963)
  run("heading (synthetic, aligned calibration, --mag-frame ${frame})" "${AHRS}"
      "${WORK_DIR}/imu_log.csv" "${WORK_DIR}/cal_aligned.json" --mag-frame ${frame})
  rms_of("${output}" "calibrated" aligned)
  if(NOT aligned STREQUAL calibrated)
    message(FATAL_ERROR "with the alignment in the calibration (--mag-frame ${frame}) "
                        "the heading error is ${aligned} deg, expected ${calibrated}")
  endif()
  if(NOT output MATCHES "calibration's alignment R")
    message(FATAL_ERROR "ahrs_heading does not say that the alignment maps h:\n${output}")
  endif()
endforeach()

set(broad "${REAL_DATA_DIR}/broad_trial21")
if(NOT EXISTS "${broad}/21_undisturbed_fast_combined_imu_dec4.csv")
  message(STATUS "SKIPPED the BROAD check: ${broad} is absent")
  return()
endif()
run("magcal_fit (BROAD)" "${FIT}" "${broad}/21_undisturbed_fast_combined_mag.csv" -o
    "${WORK_DIR}/broad_cal.json")
run("heading (BROAD)" "${AHRS}" "${broad}/21_undisturbed_fast_combined_imu_dec4.csv"
    "${WORK_DIR}/broad_cal.json" --remove-mean-offset)
rms_of("${output}" "calibrated" broad_calibrated)
# SOURCE.txt: the earth-frame field recovered with the optical truth scatters by at least
# 1.3 uT per axis (lab field inhomogeneity) across a horizontal field of 44.2 cos(69.5 deg)
# = 15.5 uT, i.e. 1.3 / 15.5 rad = 4.8 deg. 6 deg: that bound plus margin; a wrong axis
# convention or a broken calibration gives tens of degrees.
expect_less("${broad_calibrated}" 6.0 "BROAD calibrated heading error")
