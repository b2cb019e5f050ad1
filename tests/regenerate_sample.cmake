# Regenerates the bundled sample with the command README.md documents and compares it
# with the committed file.
execute_process(COMMAND ${SIM} --force -o ${OUTPUT} RESULT_VARIABLE status)
if(NOT status EQUAL 0)
  message(FATAL_ERROR "magcal_sim failed with ${status}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -E compare_files ${EXPECTED} ${OUTPUT}
                RESULT_VARIABLE different)
if(different)
  message(FATAL_ERROR "${EXPECTED} differs from what magcal_sim generates now; "
                      "regenerate it with: magcal_sim --force -o ${EXPECTED}")
endif()
