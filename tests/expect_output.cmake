# cmake -DEXE=program [-DEMULATOR=runner] -DEXPECTED=file -P expect_output.cmake
# Runs the program (through the cross build's emulator when there is one) and fails unless it
# exits with 0 and its standard output is the expected file, byte for byte.
execute_process(COMMAND ${EMULATOR} ${EXE} OUTPUT_VARIABLE out RESULT_VARIABLE rc)
if(NOT EXISTS "${EXPECTED}")
  message(FATAL_ERROR "expected output ${EXPECTED} is missing")
endif()
file(READ "${EXPECTED}" want)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${EXE} exited with ${rc}:\n${out}")
endif()
if(NOT out STREQUAL want)
  message(FATAL_ERROR "${EXE} printed\n${out}\nexpected (${EXPECTED})\n${want}")
endif()
message(STATUS "output identical to ${EXPECTED}:\n${out}")
