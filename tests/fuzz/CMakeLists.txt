# libFuzzer targets (MAGCAL_BUILD_FUZZ=ON, clang only; the `fuzz` preset sets it up).
# The library itself is built with -fsanitize=fuzzer-no-link,address,undefined by the
# preset, so its code is instrumented for coverage; each target links -fsanitize=fuzzer.
#
# Adding a target is one line here, plus fuzz_<name>.cc and its seeds in
# corpus/fuzz_<name>/; scripts/lib/test-fuzz.sh runs every target listed in
# ${CMAKE_CURRENT_BINARY_DIR}/fuzzers.txt.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MAGCAL_BUILD_FUZZ needs clang (use: cmake --preset fuzz)")
endif()

set(magcal_fuzzers "" CACHE INTERNAL "")
function(magcal_add_fuzzer name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE magcal::magcal)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  set(magcal_fuzzers ${magcal_fuzzers} ${name} CACHE INTERNAL "")
endfunction()

magcal_add_fuzzer(fuzz_read fuzz_read.cc)
magcal_add_fuzzer(fuzz_calibration_json fuzz_calibration_json.cc)
magcal_add_fuzzer(fuzz_protocol fuzz_protocol.cc)
magcal_add_fuzzer(fuzz_fit fuzz_fit.cc)

# One target name per line, for scripts/lib/test-fuzz.sh.
list(JOIN magcal_fuzzers "\n" fuzzer_lines)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/fuzzers.txt "${fuzzer_lines}\n")
