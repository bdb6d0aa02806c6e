# ctest driver: two runs of the same scenario give identical trace.csv and
# summary.json, byte for byte. Inputs: SIM, SCENARIO, RATE, OUT.
foreach(n 1 2)
  file(REMOVE_RECURSE "${OUT}/${n}")
  execute_process(COMMAND ${SIM} --scenario ${SCENARIO} --rate ${RATE} --out ${OUT}/${n} --no-plots --quiet
                  RESULT_VARIABLE rc)
endforeach()
foreach(f trace.csv summary.json)
  file(SHA256 "${OUT}/1/${f}" a)
  file(SHA256 "${OUT}/2/${f}" b)
  if(NOT a STREQUAL b)
    message(FATAL_ERROR "${f} differs between two runs")
  endif()
  message(STATUS "${f}: ${a}")
endforeach()
