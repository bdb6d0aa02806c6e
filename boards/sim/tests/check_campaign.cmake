# ctest driver: a randomised campaign. sidestep must keep every cycle of
# every run at or above d_cr (not only free of contact) and complete at
# least 95 % of the runs. Inputs: SIM, SCENARIO, RATE, RUNS, SEED, OUT,
# PEOPLE (people per run, N or MIN-MAX; default 1). With several people a
# co-worker may walk into the robot faster than it can move away (walkers
# cross the robot's reach): then the promise checked is that no cycle
# below d_cr has the robot moving towards the person, and that avoidance
# is below d_cr in no more runs than the stop baseline; the counts are
# printed.
file(REMOVE_RECURSE "${OUT}")
if(NOT DEFINED PEOPLE)
  set(PEOPLE 1)
endif()
execute_process(COMMAND ${SIM} --scenario ${SCENARIO} --rate ${RATE} --runs ${RUNS} --seed ${SEED} --people ${PEOPLE}
                        --out ${OUT} --quiet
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
if(NOT PEOPLE STREQUAL "1")
  string(JSON approaching GET "${json}" avoid runs_below_critical_robot_approaching)
  string(JSON stop_below GET "${json}" stop runs_below_critical)
  message(STATUS "several people: avoid ${below} runs below d_cr (${approaching} with the robot approaching), "
                 "${contacts} with contact; stop ${stop_below} runs below d_cr")
  if(NOT runs EQUAL RUNS OR NOT approaching EQUAL 0 OR below GREATER stop_below OR rate LESS 0.95)
    message(FATAL_ERROR "campaign criteria: runs ${runs}; avoid: ${approaching} runs below d_cr with the robot "
                        "approaching (replay the worst with --replay ${worst} --people ${PEOPLE}), ${below} below "
                        "d_cr against the stop baseline's ${stop_below}, completion ${rate}")
  endif()
elseif(NOT runs EQUAL RUNS OR NOT below EQUAL 0 OR NOT contacts EQUAL 0 OR rate LESS 0.95)
  message(FATAL_ERROR "campaign criteria: runs ${runs}; avoid: ${below} runs below d_cr (${steps} cycles; "
                      "replay the worst with --replay ${worst}), ${contacts} contacts, completion ${rate}")
endif()
