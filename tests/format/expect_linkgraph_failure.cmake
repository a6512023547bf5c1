# Configure the probe project (case CASE); it must fail with the link-graph message EXPECT.
file(REMOVE_RECURSE ${BINARY})
execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE} -B ${BINARY} -DMODULE_DIR=${MODULE_DIR}
                        -DCASE=${CASE}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc EQUAL 0)
  message(FATAL_ERROR "the link-graph check accepted the probe (case '${CASE}')")
endif()
string(REGEX REPLACE "[ \t\r\n]+" " " flat "${err}")  # CMake wraps long messages
if(NOT flat MATCHES "${EXPECT}")
  message(FATAL_ERROR "configure failed, but not with the link-graph message '${EXPECT}':\n${err}")
endif()
message(STATUS "link-graph check refused the probe (case '${CASE}') as it should")
