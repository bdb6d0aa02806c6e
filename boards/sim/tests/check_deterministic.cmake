# ctest driver: two runs of the same scenario give identical trace.csv and
# summary.json, byte for byte. Inputs: SIM, SCENARIO, RATE, OUT, ARGS
# (extra sim arguments, ;-separated).
foreach(n 1 2)
  file(REMOVE_RECURSE "${OUT}/${n}")
  execute_process(COMMAND ${SIM} --scenario ${SCENARIO} --rate ${RATE} --out ${OUT}/${n} --no-plots --quiet ${ARGS}
                  RESULT_VARIABLE rc)
  if(NOT EXISTS "${OUT}/${n}/summary.json")
    message(FATAL_ERROR "run ${n} wrote no summary.json (exit ${rc})")
  endif()
endforeach()
foreach(f trace.csv summary.json)
  file(SHA256 "${OUT}/1/${f}" a)
  file(SHA256 "${OUT}/2/${f}" b)
  if(NOT a STREQUAL b)
    message(FATAL_ERROR "${f} differs between two runs")
  endif()
  message(STATUS "${f}: ${a}")
endforeach()
