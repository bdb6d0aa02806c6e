# ctest driver: a randomised campaign. sidestep must keep every cycle of
# every run at or above d_cr (not only free of contact) and complete at
# least 95 % of the runs. Inputs: SIM, SCENARIO, RATE, RUNS, SEED, OUT.
file(REMOVE_RECURSE "${OUT}")
execute_process(COMMAND ${SIM} --scenario ${SCENARIO} --rate ${RATE} --runs ${RUNS} --seed ${SEED} --out ${OUT} --quiet
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT EXISTS "${OUT}/campaign.json")
  message(FATAL_ERROR "campaign failed (${rc}): ${out}${err}")
endif()
file(READ "${OUT}/campaign.json" json)
message(STATUS "${json}")
string(JSON runs GET "${json}" runs)
string(JSON below GET "${json}" avoid runs_below_critical)
string(JSON steps GET "${json}" avoid steps_below_critical)
string(JSON worst GET "${json}" avoid worst_run)
string(JSON contacts GET "${json}" avoid contacts)
string(JSON rate GET "${json}" avoid completion_rate)
if(NOT runs EQUAL RUNS OR NOT below EQUAL 0 OR NOT contacts EQUAL 0 OR rate LESS 0.95)
  message(FATAL_ERROR "campaign criteria: runs ${runs}; avoid: ${below} runs below d_cr (${steps} cycles; "
                      "replay the worst with --replay ${worst}), ${contacts} contacts, completion ${rate}")
endif()
