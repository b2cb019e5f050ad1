# examples/ahrs_heading: an outside program that links magcal. It builds two ways:
#   - from magcal's top level (MAGCAL_BUILD_EXAMPLES, on by default there);
#   - on its own against an installed magcal:
#       cmake -S examples/ahrs_heading -B build/ahrs -DCMAKE_PREFIX_PATH=<magcal prefix>
cmake_minimum_required(VERSION 3.25)
project(ahrs_heading LANGUAGES CXX)

if(NOT TARGET magcal::magcal)
  find_package(magcal CONFIG REQUIRED)
endif()

add_executable(ahrs_heading main.cc)
target_link_libraries(ahrs_heading PRIVATE magcal::magcal)
target_compile_features(ahrs_heading PRIVATE cxx_std_17)
