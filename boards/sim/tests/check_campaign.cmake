# ctest driver: a randomised campaign; sidestep must have no contact and a
# completion rate of at least 95 %. Inputs: SIM, SCENARIO, RATE, RUNS, OUT.
file(REMOVE_RECURSE "${OUT}")
execute_process(COMMAND ${SIM} --scenario ${SCENARIO} --rate ${RATE} --runs ${RUNS} --seed 1 --out ${OUT} --quiet
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT EXISTS "${OUT}/campaign.json")
  message(FATAL_ERROR "campaign failed (${rc}): ${out}${err}")
endif()
file(READ "${OUT}/campaign.json" json)
message(STATUS "${json}")
string(JSON runs GET "${json}" runs)
string(JSON contacts GET "${json}" avoid contacts)
string(JSON rate GET "${json}" avoid completion_rate)
if(NOT runs EQUAL RUNS OR NOT contacts EQUAL 0 OR rate LESS 0.95)
  message(FATAL_ERROR "campaign criteria: runs ${runs}, avoid contacts ${contacts}, completion ${rate}")
endif()
