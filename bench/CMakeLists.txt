# Google Benchmark programs. Speed targets live here, never in unit tests.

add_executable(fit_benchmark fit_benchmark.cc)
target_link_libraries(fit_benchmark PRIVATE magcal::magcal benchmark::benchmark)
target_compile_features(fit_benchmark PRIVATE cxx_std_17)

# Issue 12's table on the BROAD trials (bench/README.md, "Real trials"): a plain program
# on the evaluation support that the tests build (tests/support/real_trial.h).
if(TARGET magcal_eval_support)
  add_executable(real_trials real_trials.cc)
  target_link_libraries(real_trials PRIVATE magcal_eval_support)
  target_compile_features(real_trials PRIVATE cxx_std_17)
endif()

# The joint (gravity) fit against the magnitude-only fit (issue 13's speed target). It
# calls the internal module directly, so it sees src/.
add_executable(gravity_benchmark gravity_benchmark.cc)
target_link_libraries(gravity_benchmark PRIVATE magcal::magcal benchmark::benchmark)
target_include_directories(gravity_benchmark PRIVATE ${PROJECT_SOURCE_DIR}/src
                           ${PROJECT_SOURCE_DIR}/tests)
target_compile_features(gravity_benchmark PRIVATE cxx_std_17)
add_executable(gyro_benchmark gyro_benchmark.cc)
target_link_libraries(gyro_benchmark PRIVATE magcal::magcal benchmark::benchmark)
target_include_directories(gyro_benchmark PRIVATE ${PROJECT_SOURCE_DIR}/src
                           ${PROJECT_SOURCE_DIR}/tests)
target_compile_features(gyro_benchmark PRIVATE cxx_std_17)

# Issue 13 on BROAD trial 02's level half (recorded and homogeneous field).
if(TARGET magcal_eval_support)
  add_executable(gravity_real_trial gravity_real_trial.cc)
  target_link_libraries(gravity_real_trial PRIVATE magcal_eval_support)
  target_include_directories(gravity_real_trial PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_compile_features(gravity_real_trial PRIVATE cxx_std_17)
endif()
