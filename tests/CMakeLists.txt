include(GoogleTest)

# Real recordings live outside the repository; tests that use them skip when absent.
set(MAGCAL_REAL_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data/real" CACHE PATH
    "Folder of real recordings (../shared/data/real); tests skip when it is absent")

# magcal_add_test(<name> SOURCES <files...> [LIBRARIES <targets...>] [LABELS <label>])
# One GoogleTest executable, discovered test by test by ctest.
function(magcal_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBRARIES;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE magcal::magcal GTest::gtest GTest::gmock
                        GTest::gtest_main ${ARG_LIBRARIES})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src
                             ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    MAGCAL_REAL_DATA_DIR="${MAGCAL_REAL_DATA_DIR}"
    MAGCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # One label per test: gtest_discover_tests expands PROPERTIES once more, so a list
  # ("unit;slow") would reach set_tests_properties as LABELS unit plus a stray "slow".
  # Tests without a LABELS argument are "unit"; scripts/test selects by -LE slow.
  set(label unit)
  if(ARG_LABELS)
    list(GET ARG_LABELS 0 label)
    list(LENGTH ARG_LABELS label_count)
    if(label_count GREATER 1)
      message(FATAL_ERROR "magcal_add_test(${name}): one label only")
    endif()
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${label})
endfunction()

# Test support shared by the suites: the Cramer-Rao bound and the accuracy checks
# (support/crlb.h). List it in LIBRARIES to use it.
add_library(magcal_test_support STATIC support/crlb.cc)
target_link_libraries(magcal_test_support PUBLIC magcal::magcal GTest::gtest)
target_include_directories(magcal_test_support PUBLIC ${PROJECT_SOURCE_DIR}/src
                           ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_features(magcal_test_support PUBLIC cxx_std_17)

# Evaluation on real recordings with optical truth (issue 12): the BROAD trial loader and
# heading metrics (support/real_trial.h) and the peer methods (support/peer_fits.h).
# No GoogleTest inside: bench/real_trials.cc links it too.
add_library(magcal_eval_support STATIC support/real_trial.cc support/peer_fits.cc)
target_link_libraries(magcal_eval_support PUBLIC magcal::magcal)
target_include_directories(magcal_eval_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(magcal_eval_support PRIVATE
  MAGCAL_REAL_DATA_DIR="${MAGCAL_REAL_DATA_DIR}")
target_compile_features(magcal_eval_support PUBLIC cxx_std_17)
magcal_add_test(peer_fits_test SOURCES peer_fits_test.cc
                LIBRARIES magcal_eval_support Ceres::ceres)
# Label real_data: the suite reads ../shared/data/real (and skips when it is absent).
magcal_add_test(real_trial_test SOURCES real_trial_test.cc
                LIBRARIES magcal_eval_support LABELS real_data)
magcal_add_test(verdict_stability_test SOURCES verdict_stability_test.cc)
magcal_add_test(model_error_scenarios_test SOURCES model_error_scenarios_test.cc)
magcal_add_test(nonlinearity_guard_test SOURCES nonlinearity_guard_test.cc)
magcal_add_test(broad_trials_test SOURCES broad_trials_test.cc
                LIBRARIES magcal_eval_support LABELS real_data)
magcal_add_test(gravity_real_test SOURCES gravity_real_test.cc
                LIBRARIES magcal_eval_support LABELS real_data)

magcal_add_test(uncertainty_test SOURCES uncertainty_test.cc
                LIBRARIES magcal_test_support Ceres::ceres)
magcal_add_test(coverage_test SOURCES coverage_test.cc)
magcal_add_test(gram_sum_test SOURCES gram_sum_test.cc)
magcal_add_test(robust_statistics_test SOURCES robust_statistics_test.cc)

magcal_add_test(calibration_test SOURCES calibration_test.cc)
magcal_add_test(compare_test SOURCES compare_test.cc)
magcal_add_test(simulate_test SOURCES simulate_test.cc)
magcal_add_test(simulate_timing_test SOURCES simulate_timing_test.cc)

# The bundled sample is the simulator's output, byte for byte: regenerate and compare.
if(TARGET magcal_sim)
  add_test(NAME bundled_sample_is_reproducible
    COMMAND ${CMAKE_COMMAND}
      -DSIM=$<TARGET_FILE:magcal_sim>
      -DEXPECTED=${PROJECT_SOURCE_DIR}/examples/data/mpu9250_sample.csv
      -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/regenerated_sample.csv
      -P ${CMAKE_CURRENT_SOURCE_DIR}/regenerate_sample.cmake)
  set_tests_properties(bundled_sample_is_reproducible PROPERTIES LABELS "unit")
endif()
magcal_add_test(algebraic_fit_test SOURCES algebraic_fit_test.cc)
magcal_add_test(fit_test SOURCES fit_test.cc)
magcal_add_test(fit_failure_test SOURCES fit_failure_test.cc)
magcal_add_test(protocol_test SOURCES protocol_test.cc)
magcal_add_test(read_test SOURCES read_test.cc)
magcal_add_test(column_names_test SOURCES column_names_test.cc)
magcal_add_test(reader_layout_test SOURCES reader_layout_test.cc)
magcal_add_test(accel_merge_test SOURCES accel_merge_test.cc)
magcal_add_test(sensor_guess_test SOURCES sensor_guess_test.cc)
magcal_add_test(line_reader_test SOURCES line_reader_test.cc)
magcal_add_test(subsample_test SOURCES subsample_test.cc)
magcal_add_test(json_test SOURCES json_test.cc)
magcal_add_test(save_calibration_test SOURCES save_calibration_test.cc)
magcal_add_test(readme_library_test SOURCES readme_library_test.cc)
magcal_add_test(solver_logging_test SOURCES solver_logging_test.cc)
magcal_add_test(ellipsoid_test SOURCES ellipsoid_test.cc LIBRARIES Ceres::ceres)
magcal_add_test(refine_test SOURCES refine_test.cc)
magcal_add_test(gravity_fit_test SOURCES gravity_fit_test.cc)
magcal_add_test(gravity_choice_test SOURCES gravity_choice_test.cc)
magcal_add_test(gravity_fit_cost_test SOURCES gravity_fit_cost_test.cc)
magcal_add_test(gyro_fit_test SOURCES gyro_fit_test.cc)
magcal_add_test(gravity_fit_crlb_test SOURCES gravity_fit_crlb_test.cc LABELS slow)
magcal_add_test(apply_test SOURCES apply_test.cc)
magcal_add_test(export_test SOURCES export_test.cc)
target_compile_definitions(export_test PRIVATE MAGCAL_C_COMPILER="${CMAKE_C_COMPILER}")
magcal_add_test(plot_svg_test SOURCES plot_svg_test.cc)
# The SVG report of 10^6 samples, parsed by python3's xml.etree: an XML parser that is
# not ours (tests/svg_check.h is the in-process one).
find_package(Python3 COMPONENTS Interpreter)
add_executable(plot_svg_sample plot_svg_sample.cc)
target_link_libraries(plot_svg_sample PRIVATE magcal::magcal)
if(Python3_Interpreter_FOUND)
  add_test(NAME plot_svg_xml_etree
           COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_svg.py
                   --generate $<TARGET_FILE:plot_svg_sample>
                   ${CMAKE_CURRENT_BINARY_DIR}/plot_svg_sample.svg 1000000)
  set_tests_properties(plot_svg_xml_etree PROPERTIES LABELS unit)
else()
  message(WARNING "python3 not found: the xml.etree check of the SVG report is not run")
endif()
add_subdirectory(consumer)
# apps/common: the files the apps write (one --force rule, the atomic writer).
if(TARGET magcal_apps_common)
  magcal_add_test(output_file_test SOURCES output_file_test.cc LIBRARIES magcal_apps_common
                  LABELS cli)
endif()
if(TARGET magcal_fit)
  magcal_add_test(magcal_fit_cli_test SOURCES magcal_fit_cli_test.cc LABELS cli)
  target_compile_definitions(magcal_fit_cli_test PRIVATE
    MAGCAL_FIT_PATH="$<TARGET_FILE:magcal_fit>")
  add_dependencies(magcal_fit_cli_test magcal_fit)
endif()
if(TARGET magcal_fit)
  magcal_add_test(magcal_fit_exports_test SOURCES magcal_fit_exports_test.cc LABELS cli)
  target_compile_definitions(magcal_fit_exports_test PRIVATE
    MAGCAL_FIT_PATH="$<TARGET_FILE:magcal_fit>" MAGCAL_C_COMPILER="${CMAKE_C_COMPILER}")
  add_dependencies(magcal_fit_exports_test magcal_fit)
endif()
add_subdirectory(firmware)

# examples/ahrs_heading end to end: synthetic truth, then BROAD's optical truth.
if(TARGET ahrs_heading AND TARGET magcal_fit)
  add_test(NAME ahrs_heading_end_to_end
           COMMAND ${CMAKE_COMMAND} -DAHRS=$<TARGET_FILE:ahrs_heading>
                   -DFIT=$<TARGET_FILE:magcal_fit>
                   -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/ahrs_heading
                   -DREAL_DATA_DIR=${MAGCAL_REAL_DATA_DIR}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/ahrs_heading_test.cmake)
  set_tests_properties(ahrs_heading_end_to_end PROPERTIES LABELS "unit;example")
endif()

# The accuracy suite is slow (hundreds of fits): labelled so that the sanitizer stage
# (-LE slow) skips it; accuracy_smoke_test runs two trials of each scenario there.
magcal_add_test(accuracy_test SOURCES accuracy_test.cc
                LIBRARIES magcal_test_support Ceres::ceres LABELS slow)
magcal_add_test(accuracy_smoke_test SOURCES accuracy_test.cc
                LIBRARIES magcal_test_support Ceres::ceres)
target_compile_definitions(accuracy_smoke_test PRIVATE MAGCAL_ACCURACY_SMOKE_ONLY)
magcal_add_test(real_data_test SOURCES real_data_test.cc)

# magcal_log end to end, with magcal_sim --pty as the device.
if(TARGET magcal_log AND TARGET magcal_sim)
  foreach(test IN ITEMS magcal_log_test magcal_log_inertial_test magcal_log_soak_test
               magcal_log_reconnect_test)
    if(test STREQUAL magcal_log_soak_test)
      set(labels LABELS slow)
    else()
      set(labels)
    endif()
    magcal_add_test(${test} SOURCES ${test}.cc
                    LIBRARIES magcal_log_core nlohmann_json::nlohmann_json ${labels})
    target_compile_definitions(${test} PRIVATE
      MAGCAL_LOG_BIN="$<TARGET_FILE:magcal_log>"
      MAGCAL_SIM_BIN="$<TARGET_FILE:magcal_sim>")
    add_dependencies(${test} magcal_log magcal_sim)
  endforeach()
endif()

# magcal_sim --pty's words and keys, with a reader that leaves.
if(TARGET magcal_sim)
  magcal_add_test(magcal_sim_pty_test SOURCES magcal_sim_pty_test.cc LABELS cli)
  target_compile_definitions(magcal_sim_pty_test PRIVATE
    MAGCAL_SIM_BIN="$<TARGET_FILE:magcal_sim>")
  add_dependencies(magcal_sim_pty_test magcal_sim)
endif()

# magcal_log's live status on a terminal of 80 x 24, and of 200 x 50 (tmux): at most 3
# status lines on the screen after 10 s (tests/magcal_log_tty_test.py, about 11 s each). Skips (77) without tmux
# except under CI=true: scripts/lib/common.sh installs it.
if(TARGET magcal_log AND TARGET magcal_sim AND Python3_Interpreter_FOUND)
  foreach(size IN ITEMS 80x24 200x50)
    string(REPLACE "x" ";" columns_rows ${size})
    list(GET columns_rows 0 columns)
    list(GET columns_rows 1 rows)
    set(name magcal_log_tty)
    if(NOT size STREQUAL 80x24)
      set(name magcal_log_tty_${size})
    endif()
    add_test(NAME ${name}
             COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/magcal_log_tty_test.py
                     --log $<TARGET_FILE:magcal_log> --sim $<TARGET_FILE:magcal_sim>
                     --work ${CMAKE_CURRENT_BINARY_DIR}/${name}
                     --columns ${columns} --rows ${rows})
    set_tests_properties(${name} PROPERTIES LABELS slow SKIP_RETURN_CODE 77 TIMEOUT 120)
  endforeach()
endif()

# magcal_log's live status words; --web's server in process (refusals, stream, save).
if(TARGET magcal_log_core)
  magcal_add_test(status_words_test SOURCES status_words_test.cc LIBRARIES magcal_log_core)
endif()
if(TARGET magcal_log_web)
  magcal_add_test(web_server_test SOURCES web_server_test.cc
                  LIBRARIES magcal_log_web nlohmann_json::nlohmann_json)
endif()

# magcal_log --web in headless Chromium: magcal_sim --pty as the device, Debian's
# chromium driven by python3-selenium through chromedriver (tests/web/web_view_test.py,
# about 6 s). Label "web". It skips (77) when the browser is missing, except under
# CI=true, where that fails: scripts/lib/common.sh installs it. The interpreter must
# import selenium and PIL (Debian's python3, not a pyenv shim's); without one the script
# runs on any python3 to say what is missing.
if(TARGET magcal_log AND TARGET magcal_sim AND TARGET magcal_fit)
  function(magcal_python_has_selenium result candidate)
    execute_process(COMMAND "${candidate}" -c "import selenium, PIL"
                    RESULT_VARIABLE status OUTPUT_QUIET ERROR_QUIET)
    if(NOT status EQUAL 0)
      set(${result} FALSE PARENT_SCOPE)
    endif()
  endfunction()
  find_program(MAGCAL_WEB_TEST_PYTHON NAMES python3 VALIDATOR magcal_python_has_selenium
               DOC "python3 with selenium and PIL, for the browser test of magcal_log --web")
  set(web_test_python "${MAGCAL_WEB_TEST_PYTHON}")
  if(NOT MAGCAL_WEB_TEST_PYTHON)
    find_program(web_test_python NAMES python3)
  endif()
  if(web_test_python)
    add_test(NAME magcal_log_web_view
             COMMAND ${web_test_python} ${CMAKE_CURRENT_SOURCE_DIR}/web/web_view_test.py
                     --log $<TARGET_FILE:magcal_log> --sim $<TARGET_FILE:magcal_sim>
                     --fit $<TARGET_FILE:magcal_fit>
                     --screenshot ${CMAKE_CURRENT_BINARY_DIR}/web_view.png)
    set_tests_properties(magcal_log_web_view PROPERTIES
                         LABELS web SKIP_RETURN_CODE 77 TIMEOUT 120)
  else()
    message(WARNING "no python3: the browser test of magcal_log --web is not run")
  endif()
endif()
magcal_add_test(direction_balance_test SOURCES direction_balance_test.cc)
magcal_add_test(residual_structure_test SOURCES residual_structure_test.cc)
magcal_add_test(heading_error_test SOURCES heading_error_test.cc)
