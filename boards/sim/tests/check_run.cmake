# ctest driver: run sidestep-sim on one scenario, then assert from its
# summary.json. Inputs: SIM, SCENARIO, RATE, OUT, EXPECT (pass|fail|safe;
# safe: no cycle below d_cr, no contact, and the only failed criteria are
# those named in ALLOWED, |-separated prefixes of the failure messages), ARGS
# (extra sim arguments, ;-separated), PERSON_POLICY (set: the run must have
# kept a remembered person and stopped for a lost one), CONSERVATIVE_MIN (the
# run must have lost samples and placed stale segments as reach spheres in at
# least this many cycles), APPROACHING_MIN (the
# run must count at least this many cycles below d_cr with the robot moving
# towards the person), CALIBRATION_HEADING_DEG (the calibration step used
# this heading, calibrated all five sensors, and no endpoint left its chain
# bound).
file(REMOVE_RECURSE "${OUT}")
execute_process(COMMAND ${SIM} --scenario ${SCENARIO} --rate ${RATE} --out ${OUT} --no-plots --quiet ${ARGS}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message(STATUS "${out}${err}")
if(NOT EXISTS "${OUT}/summary.json")
  message(FATAL_ERROR "no summary.json (exit ${rc})")
endif()
file(READ "${OUT}/summary.json" json)
string(JSON passed GET "${json}" passed)
string(JSON contact GET "${json}" contact)
string(JSON min_d GET "${json}" min_distance_m)
string(JSON d_cr GET "${json}" critical_distance_m)
string(JSON ratio GET "${json}" max_joint_speed_ratio)
string(JSON nfailed LENGTH "${json}" failed)
message(STATUS "passed=${passed} contact=${contact} min_distance=${min_d} d_cr=${d_cr} max_speed_ratio=${ratio}")
if(EXPECT STREQUAL "pass")
  if(NOT passed OR contact OR NOT nfailed EQUAL 0 OR NOT rc EQUAL 0)
    message(FATAL_ERROR "expected the scenario's criteria to pass: ${json}")
  endif()
  if(min_d LESS_EQUAL d_cr OR ratio GREATER 1.0)
    message(FATAL_ERROR "summary inconsistent with passed: ${json}")
  endif()
elseif(EXPECT STREQUAL "safe")
  string(JSON below GET "${json}" steps_below_critical)
  if(contact OR NOT below EQUAL 0 OR min_d LESS_EQUAL d_cr)
    message(FATAL_ERROR "expected the margin kept: ${below} cycles below d_cr: ${json}")
  endif()
  string(REPLACE "|" ";" ALLOWED "${ALLOWED}")
  if(nfailed GREATER 0)
    math(EXPR last "${nfailed} - 1")
    foreach(i RANGE ${last})
      string(JSON why GET "${json}" failed ${i})
      set(allowed_one OFF)
      foreach(a ${ALLOWED})
        string(FIND "${why}" "${a}" at)
        if(at EQUAL 0)
          set(allowed_one ON)
        endif()
      endforeach()
      if(NOT allowed_one)
        message(FATAL_ERROR "failed on a criterion outside ALLOWED (${ALLOWED}): ${why}")
      endif()
      message(STATUS "allowed failure: ${why}")
    endforeach()
  endif()
else()
  # Exit 5: the run ended and missed its criteria (boards/common's cli.hpp).
  if(passed OR nfailed EQUAL 0 OR NOT rc EQUAL 5)
    message(FATAL_ERROR "expected the criteria to fail with exit 5 (got ${rc}): ${json}")
  endif()
endif()
# The person policy was exercised: cycles on a remembered person, and a stop.
if(DEFINED PERSON_POLICY)
  string(JSON remembered GET "${json}" steps_person_remembered)
  string(JSON stopped GET "${json}" steps_person_stop)
  message(STATUS "person policy: ${remembered} cycles remembered, ${stopped} cycles stopped")
  if(NOT remembered GREATER 0 OR NOT stopped GREATER 0)
    message(FATAL_ERROR "the person policy did not act: ${json}")
  endif()
endif()
# The calibration step used the commissioned heading and calibrated every sensor.
if(DEFINED CALIBRATION_HEADING_DEG)
  string(JSON heading GET "${json}" sensors calibration heading_deg)
  string(JSON calibrated GET "${json}" sensors calibration sensors_calibrated)
  string(JSON bound_exceeded GET "${json}" sensors chain_bound_exceeded)
  message(STATUS "calibration: heading ${heading} deg, ${calibrated} sensors; ${bound_exceeded} endpoints beyond the chain bound")
  math(EXPR want "${CALIBRATION_HEADING_DEG}")
  if(NOT heading EQUAL want OR NOT calibrated EQUAL 5 OR NOT bound_exceeded EQUAL 0)
    message(FATAL_ERROR "the calibration step: ${json}")
  endif()
endif()
if(DEFINED CONSERVATIVE_MIN)
  # A sensor dropout with the laser's base fresh: the stale segments became
  # reach spheres in at least this many cycles, and samples were lost.
  string(JSON conservative GET "${json}" sensors steps_conservative)
  string(JSON dropped GET "${json}" sensors imu_dropped)
  message(STATUS "sensor dropout: ${dropped} samples lost, ${conservative} cycles with a reach sphere")
  if(conservative LESS CONSERVATIVE_MIN OR NOT dropped GREATER 0)
    message(FATAL_ERROR "expected reach spheres in at least ${CONSERVATIVE_MIN} cycles: ${json}")
  endif()
endif()
if(DEFINED APPROACHING_MIN)
  string(JSON approaching GET "${json}" steps_below_critical_robot_approaching)
  string(JSON below GET "${json}" steps_below_critical)
  message(STATUS "${below} cycles below d_cr, ${approaching} with the robot approaching")
  if(approaching LESS APPROACHING_MIN)
    message(FATAL_ERROR "expected at least ${APPROACHING_MIN} cycles below d_cr with the robot approaching: ${json}")
  endif()
endif()
# The laser path (--human-source laser): every scan went through the driver
# and the base-position error stays within LASER_P95_MAX (m) at p95.
if(DEFINED LASER_P95_MAX)
  string(JSON source GET "${json}" human_source)
  string(JSON scans GET "${json}" laser scans)
  string(JSON lost GET "${json}" laser scans_lost)
  string(JSON p95 GET "${json}" laser position_error_p95_m)
  message(STATUS "laser: ${scans} scans, ${lost} lost, p95 error ${p95} m")
  if(NOT source MATCHES "^(laser|sensors)$" OR scans LESS 50 OR NOT lost EQUAL 0 OR p95 GREATER LASER_P95_MAX)
    message(FATAL_ERROR "laser path out of bounds: ${json}")
  endif()
endif()
# The IMU suit (--human-source sensors): IMU samples through the Tech-IMU
# driver every 10 ms (or, --imu-link xbus and liberty, the Xbus or the Liberty driver's stream), none lost or
# implausible, the capsule endpoint error
# within SENSORS_P95_MAX (m) at p95, and never beyond the estimate's own
# bound for its IMU chain (the part of the bound that is not the laser's;
# the Liberty's tracker estimate has no laser: its whole bound). LINK, if
# set, is the suit the run must have used (the board's imu_suit.link).
if(DEFINED SENSORS_P95_MAX)
  string(JSON source GET "${json}" human_source)
  string(JSON samples GET "${json}" sensors imu_samples)
  string(JSON polls GET "${json}" sensors imu_polls)
  string(JSON no_reply GET "${json}" sensors imu_no_reply)
  string(JSON implausible GET "${json}" sensors imu_implausible)
  string(JSON p95 GET "${json}" sensors endpoint_error_p95_m)
  string(JSON chain GET "${json}" sensors chain_bound_exceeded)
  message(STATUS "sensors: ${samples} IMU samples from ${polls} polls, endpoint error p95 ${p95} m, "
                 "${chain} endpoints beyond the IMU chain's bound")
  math(EXPR expected "5 * ${polls} - 5")
  string(JSON link GET "${json}" sensors imu_link)
  if(DEFINED LINK AND NOT link STREQUAL LINK)
    message(FATAL_ERROR "the suit was ${link}, expected ${LINK}")
  endif()
  if(link STREQUAL "xbus" OR link STREQUAL "liberty")
    # Five MTis streaming at 100 Hz, or the Liberty's five stations at 240
    # Hz, from before t = 0: at least that rate / RATE samples per sensor
    # and control step, none missed, none with a bad checksum (the Liberty:
    # no framing error), every step in lockstep.
    set(hz 100)
    if(link STREQUAL "liberty")
      set(hz 240)
    endif()
    string(JSON steps GET "${json}" sensors steps_estimated)
    string(JSON missed GET "${json}" sensors imu_missed)
    string(JSON checksum GET "${json}" sensors imu_checksum_errors)
    string(JSON lockstep GET "${json}" sensors imu_lockstep_timeouts)
    math(EXPR expected "5 * ${hz} * ${steps} / ${RATE}")
    message(STATUS "sensors (${link}): ${missed} missed, ${checksum} checksum or framing errors, "
                   "${lockstep} lockstep timeouts")
    if(NOT missed EQUAL 0 OR NOT checksum EQUAL 0 OR NOT lockstep EQUAL 0)
      message(FATAL_ERROR "${link} suit out of bounds: ${json}")
    endif()
  endif()
  if(NOT source STREQUAL "sensors" OR samples LESS expected OR NOT no_reply EQUAL 0 OR NOT implausible EQUAL 0
     OR p95 GREATER SENSORS_P95_MAX OR NOT chain EQUAL 0)
    message(FATAL_ERROR "sensors path out of bounds: ${json}")
  endif()
endif()
