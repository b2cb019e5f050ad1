# Consumer projects, built by ctest as a user would build them:
#   consumer_find_package     installs this build tree to a temporary prefix with
#                             `cmake --install`, then configures and builds a project that
#                             does find_package(magcal CONFIG REQUIRED), runs it, and checks
#                             magcal.pc with pkg-config; then builds examples/ahrs_heading
#                             standalone against the same prefix and runs it on its
#                             synthetic data set.
#   consumer_add_subdirectory a project that add_subdirectory()s the magcal source tree.
# Both pass the compilers and flags of this build on (the sanitizer build needs them).
set(consumer_args
  -DMODE=@MODE@
  -DMAGCAL_SOURCE_DIR=${PROJECT_SOURCE_DIR}
  -DMAGCAL_BINARY_DIR=${PROJECT_BINARY_DIR}
  -DCONSUMER_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/@MODE@
  -DEXAMPLE_SOURCE_DIR=${PROJECT_SOURCE_DIR}/examples/ahrs_heading
  -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/@MODE@
  -DGENERATOR=${CMAKE_GENERATOR}
  -DBUILD_TYPE=$<CONFIG>
  -DC_COMPILER=${CMAKE_C_COMPILER}
  -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
  "-DC_FLAGS=${CMAKE_C_FLAGS}"
  "-DCXX_FLAGS=${CMAKE_CXX_FLAGS}"
  "-DEXE_LINKER_FLAGS=${CMAKE_EXE_LINKER_FLAGS}"
  "-DSHARED_LINKER_FLAGS=${CMAKE_SHARED_LINKER_FLAGS}"
  "-DCOMPILER_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER}")

if(MAGCAL_INSTALL)
  string(REPLACE "@MODE@" "find_package" args "${consumer_args}")
  add_test(NAME consumer_find_package
           COMMAND ${CMAKE_COMMAND} ${args} -P ${CMAKE_CURRENT_SOURCE_DIR}/run_consumer.cmake)
  set_tests_properties(consumer_find_package PROPERTIES LABELS "consumer;slow" TIMEOUT 900)
endif()

# Both build whole projects (about a minute each on two cores): labelled slow, so the
# sanitizer stage of scripts/test leaves them to the release stage.
string(REPLACE "@MODE@" "add_subdirectory" args "${consumer_args}")
add_test(NAME consumer_add_subdirectory
         COMMAND ${CMAKE_COMMAND} ${args} -P ${CMAKE_CURRENT_SOURCE_DIR}/run_consumer.cmake)
set_tests_properties(consumer_add_subdirectory PROPERTIES LABELS "consumer;slow" TIMEOUT 900)
