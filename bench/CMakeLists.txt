# Google Benchmark programs. Speed targets live here, never in unit tests.

add_executable(fit_benchmark fit_benchmark.cc)
target_link_libraries(fit_benchmark PRIVATE magcal::magcal benchmark::benchmark)
target_compile_features(fit_benchmark PRIVATE cxx_std_17)
