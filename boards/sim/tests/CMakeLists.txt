# The shipped scenarios in ctest: each must meet its own criteria at 25 Hz
# and at 1 kHz; with the repulsion gains at zero config1-y must fail them;
# and a 200-run randomised campaign per rate has no contact and >= 95 %
# completion.
set(sim $<TARGET_FILE:sidestep-sim>)
# A variant of a shipped scenario whose board file gets extra keys: writes
# OUT-board.yaml (the board plus EXTRA) and OUT.yaml (the scenario, pointing
# at it) into the build folder.
function(scenario_variant out scenario board extra)
  file(READ ${CMAKE_CURRENT_SOURCE_DIR}/../scenarios/${scenario}.yaml text)
  file(READ ${PROJECT_SOURCE_DIR}/boards/cells/${board}.yaml board_text)
  # The extra key replaces the board's own (a one-line top-level key): YAML
  # takes no key twice.
  string(REGEX MATCH "^[a-z_]+:" key "${extra}")
  if(key)
    string(REGEX REPLACE "(^|\n)${key}[^\n]*" "" board_text "${board_text}")
  endif()
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/${out}-board.yaml "${board_text}${extra}\n")
  string(REPLACE "board: ${board}" "board: ${CMAKE_CURRENT_BINARY_DIR}/${out}-board.yaml" text "${text}")
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/${out}.yaml "${text}")
endfunction()
foreach(scenario config1-y config1-z config1-xy config1-xy-closing config2 config3 two-hands two-coworkers coworkers-line-y)
  set(rates 25 1000)
  if(SIDESTEP_SANITIZE AND scenario MATCHES "coworkers")
    set(rates 25)  # the sanitizer build's time goes to the paper's scenarios
  endif()
  foreach(rate ${rates})
    add_test(NAME sim.${scenario}.${rate}Hz
             COMMAND ${CMAKE_COMMAND} -DSIM=${sim} -DSCENARIO=${scenario} -DRATE=${rate} -DEXPECT=pass
                     -DOUT=${CMAKE_CURRENT_BINARY_DIR}/out/${scenario}-${rate}
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/check_run.cmake)
    set_tests_properties(sim.${scenario}.${rate}Hz PROPERTIES LABELS sim)
  endforeach()
endforeach()
# Behind the real robot-link drivers and their emulators, over loopback:
# one scenario per link here (the five scenarios x links table is
# boards/sim/links.sh). The sanitizer build runs the FRI one at 5 ms.
# Over DirectServo every criterion holds but the 2 mm on the working
# segment: the server's own smoothing trails each target (2.6 mm; see
# docs/scenarios.md), which the law cannot see.
add_test(NAME sim.config3.kst_25Hz
         COMMAND ${CMAKE_COMMAND} -DSIM=${sim} -DSCENARIO=config3 -DRATE=25 -DEXPECT=safe
                 -DALLOWED=working_deviation_at_most_m
                 "-DARGS=--robot-link;kst" -DOUT=${CMAKE_CURRENT_BINARY_DIR}/out/config3-kst
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_run.cmake)
add_test(NAME sim.config2.fri_5ms
         COMMAND ${CMAKE_COMMAND} -DSIM=${sim} -DSCENARIO=config2 -DRATE=200 -DEXPECT=pass
                 "-DARGS=--robot-link;fri" -DOUT=${CMAKE_CURRENT_BINARY_DIR}/out/config2-fri
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_run.cmake)
set_tests_properties(sim.config3.kst_25Hz sim.config2.fri_5ms PROPERTIES LABELS sim)
add_test(NAME sim.config1-y.zero_repulsion_fails
         COMMAND ${CMAKE_COMMAND} -DSIM=${sim} -DSCENARIO=config1-y -DRATE=25 -DEXPECT=fail
                 "-DARGS=--set;k1_mps=0;--set;k2=0"
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/out/zero-gains
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_run.cmake)
# The two-hands trap: the paper's closest-pair law chatters between the
# hands and is held 10 cm off the path's end by the hand that stays.
add_test(NAME sim.two-hands.closest_pair_misses_the_end
         COMMAND ${CMAKE_COMMAND} -DSIM=${sim} -DSCENARIO=two-hands -DRATE=25 -DEXPECT=fail
                 "-DARGS=--repulsion;closest_pair"
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/out/two-hands-closest
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_run.cmake)
set_tests_properties(sim.two-hands.closest_pair_misses_the_end PROPERTIES LABELS sim)
add_test(NAME sim.config3.stop_baseline_is_touched
         COMMAND ${CMAKE_COMMAND} -DSIM=${sim} -DSCENARIO=config3 -DRATE=25 -DEXPECT=fail
                 "-DARGS=--strategy;stop"
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/out/stop
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_run.cmake)
# The campaigns of the acceptance criteria run in the optimised builds; the
# sanitizer build runs a short one (the same code, under ASan and UBSan).
# Each entry: rate, runs, seed, people per run. The long campaigns (10 000
# runs at 25 Hz, 1000 at 1 kHz, several seeds; one to three people) are
# boards/sim/campaigns.sh.
if(SIDESTEP_SANITIZE)
  set(campaigns "25 20 1 1" "25 10 3 1-3")
else()
  set(campaigns "25 1000 1 1" "25 1000 2 1" "1000 100 1 1" "25 500 3 1-3" "1000 50 3 1-3")
endif()
foreach(c ${campaigns})
  separate_arguments(c)
  list(GET c 0 rate)
  list(GET c 1 runs)
  list(GET c 2 seed)
  list(GET c 3 people)
  set(name sim.campaign.${rate}Hz.seed${seed})
  if(NOT people STREQUAL "1")
    set(name ${name}.people${people})
  endif()
  add_test(NAME ${name}
           COMMAND ${CMAKE_COMMAND} -DSIM=${sim} -DSCENARIO=config3 -DRATE=${rate} -DRUNS=${runs} -DSEED=${seed}
                   -DPEOPLE=${people} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/out/campaign-${rate}-${seed}-${people}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/check_campaign.cmake)
  # The longest of the simulation's tests: started early (ctest starts the
  # costliest first), beside the cell's end-to-end runs.
  set_tests_properties(${name} PROPERTIES LABELS sim TIMEOUT 900 COST 100)
endforeach()
# The count the several-people campaigns rest on (cycles below d_cr with
# the robot moving towards the person) can fail: the stop baseline without
# its supervisor is nothing but the path, and drives into config1-y's
# forearm.
scenario_variant(config1-y-unsupervised config1-y paper-c1-line-y "supervisor: {enabled: false}")
add_test(NAME sim.config1-y.unsupervised_robot_approaches
         COMMAND ${CMAKE_COMMAND} -DSIM=${sim} -DSCENARIO=${CMAKE_CURRENT_BINARY_DIR}/config1-y-unsupervised.yaml
                 -DRATE=25 -DEXPECT=fail "-DARGS=--strategy;stop" -DAPPROACHING_MIN=10
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/out/unsupervised
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_run.cmake)
set_tests_properties(sim.config1-y.unsupervised_robot_approaches PROPERTIES LABELS sim)
# A campaign's command plus --replay K replays its run K: the replayed run's
# closest approach is the one the campaign recorded for run K.
add_test(NAME sim.campaign.replay_is_run_k
         COMMAND ${CMAKE_COMMAND} -DSIM=${sim} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/out/replay
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_replay.cmake)
set_tests_properties(sim.campaign.replay_is_run_k PROPERTIES LABELS sim)
# The laser path in the loop: the three paper configurations with the
# human's base position from the emulated TiM781S, the real driver and the
# leg perception. Criteria as with ground truth; p95 base error <= 6 cm.
# config1-y: d_cr_effective carries the tracker's 6 cm error bound, and the
# path's end then lies inside the inflated forearm's band: the robot keeps
# the larger margin and stops 1 to 3 cm short of the end (docs/scenarios.md;
# the precise return is the smoothness issue's). Everything else must pass.
# The person from the paper's sensors (--human-source sensors; the suit is
# the board's imu_suit.link). In configurations 1 and 2, as in the paper, a
# Polhemus Liberty on one pty: its five sensors' positions and orientations
# place every segment (core/tracker_body.hpp), with the position, mounting
# and orientation errors of the board's tracker model rendered. In
# configuration 3 five Tech-IMUs on an in-process CAN bus and the laser's
# base (core/body_estimate.hpp), with the imu_suit model's errors. All five
# scenarios must pass, and check_run.cmake checks the sensors' own bounds
# (p95 within 2 cm for the tracker, 8 cm for the IMU chain, nothing beyond
# the bound). The same IMU suits on the configuration 1 and 2 cells
# (--imu-link technaid|xbus): the chain's bound (0.16 m at the hands)
# inflates the capsules and the robot keeps the wider berth: config1-xy and
# config2 pass; config1-y and config1-z keep the margin but stop short of
# the path's end (docs/scenarios.md). The sanitizer build runs the five
# board suits, Xbus config3 and Tech-IMU config2.
function(sensors_expect scenario link out)
  set(e "-DEXPECT=pass")
  if(NOT link STREQUAL "liberty" AND scenario STREQUAL "config1-y")
    set(e "-DEXPECT=safe" "-DALLOWED=goal_reached|completion_time_at_most_s|min_distance_at_most_m")
  elseif(NOT link STREQUAL "liberty" AND scenario STREQUAL "config1-z")
    set(e "-DEXPECT=safe" "-DALLOWED=goal_reached|completion_time_at_most_s")
  endif()
  set(p95 0.08)
  if(link STREQUAL "liberty")
    set(p95 0.02)
  endif()
  set(${out} ${e} -DLINK=${link} -DLASER_P95_MAX=0.06 -DSENSORS_P95_MAX=${p95} PARENT_SCOPE)
endfunction()
foreach(scenario config1-y config2 config3)
  set(expect "-DEXPECT=pass")
  if(scenario STREQUAL "config1-y")
    set(expect "-DEXPECT=safe" "-DALLOWED=goal_reached|completion_time_at_most_s")
  endif()
  add_test(NAME sim.${scenario}.laser
           COMMAND ${CMAKE_COMMAND} -DSIM=${sim} -DSCENARIO=${scenario} -DRATE=25 ${expect}
                   "-DARGS=--human-source;laser" -DLASER_P95_MAX=0.06
                   -DOUT=${CMAKE_CURRENT_BINARY_DIR}/out/${scenario}-laser
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/check_run.cmake)
  set_tests_properties(sim.${scenario}.laser PROPERTIES LABELS sim)
endforeach()
foreach(scenario config1-y config1-z config1-xy config2 config3)
  set(link liberty)
  if(scenario STREQUAL "config3")
    set(link technaid)
  endif()
  sensors_expect(${scenario} ${link} expect)
  add_test(NAME sim.${scenario}.sensors
           COMMAND ${CMAKE_COMMAND} -DSIM=${sim} -DSCENARIO=${scenario} -DRATE=25 ${expect}
                   "-DARGS=--human-source;sensors" -DOUT=${CMAKE_CURRENT_BINARY_DIR}/out/${scenario}-sensors
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/check_run.cmake)
  set_tests_properties(sim.${scenario}.sensors PROPERTIES LABELS sim)
endforeach()
foreach(link technaid xbus liberty)
  if(link STREQUAL "technaid")
    set(scenarios config2)
    if(NOT SIDESTEP_SANITIZE)
      list(APPEND scenarios config1-y config1-z config1-xy)
    endif()
  elseif(link STREQUAL "xbus")
    set(scenarios config3)
    if(NOT SIDESTEP_SANITIZE)
      list(APPEND scenarios config2 config1-y config1-z config1-xy)
    endif()
  else()
    set(scenarios)
    if(NOT SIDESTEP_SANITIZE)
      list(APPEND scenarios config3)
    endif()
  endif()
  foreach(scenario ${scenarios})
    sensors_expect(${scenario} ${link} expect)
    add_test(NAME sim.${scenario}.sensors_${link}
             COMMAND ${CMAKE_COMMAND} -DSIM=${sim} -DSCENARIO=${scenario} -DRATE=25 ${expect}
                     "-DARGS=--human-source;sensors;--imu-link;${link}"
                     -DOUT=${CMAKE_CURRENT_BINARY_DIR}/out/${scenario}-sensors-${link}
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/check_run.cmake)
    set_tests_properties(sim.${scenario}.sensors_${link} PROPERTIES LABELS sim)
  endforeach()
endforeach()
# Unknown is not empty, in the loop: the person is hidden from the scanner
# from 2 s to 5 s while reaching over the card. The core's person policy
# keeps them (inflated), then stops the cell, and resumes when they are seen
# again: criteria pass. The negative control trusts empty scans after 40 ms
# (nobody seen means nobody there, the old board behaviour) and touches the
# hand.
add_test(NAME sim.config3.laser_occluded_person_is_kept
         COMMAND ${CMAKE_COMMAND} -DSIM=${sim} -DSCENARIO=config3 -DRATE=25 -DEXPECT=pass
                 "-DARGS=--human-source;laser;--occlude;2.0;5.0" -DPERSON_POLICY=1
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/out/config3-occluded
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_run.cmake)
scenario_variant(config3-trusting config3 paper-c3-door-card "person_policy: {timeout_s: 0.04, trust_empty_scan: true}")
add_test(NAME sim.config3.laser_occluded_trusting_empty_fails
         COMMAND ${CMAKE_COMMAND} -DSIM=${sim} -DSCENARIO=${CMAKE_CURRENT_BINARY_DIR}/config3-trusting.yaml -DRATE=25
                 -DEXPECT=fail "-DARGS=--human-source;laser;--occlude;2.0;5.0"
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/out/config3-trusting
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_run.cmake)
add_test(NAME sim.config3.sensors_occluded_person_is_kept
         COMMAND ${CMAKE_COMMAND} -DSIM=${sim} -DSCENARIO=config3 -DRATE=25 -DEXPECT=pass
                 "-DARGS=--human-source;sensors;--occlude;2.0;5.0" -DPERSON_POLICY=1
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/out/config3-sensors-occluded
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_run.cmake)
# The same with the suit's link dropping out (--sensor-dropout: samples lost
# on their way to the body estimate). The Liberty (config1-z, 1.0 to 2.5 s,
# the arm in the way): the tracker's chest goes stale, the cell keeps the
# person as last seen, inflated, then stops, and resumes when the records
# return; the run passes. The Tech-IMUs on the laser's base (config3, 3 to
# 4 s): the stale segments become reach spheres about their joints.
add_test(NAME sim.config1-z.sensors_dropout_person_is_kept
         COMMAND ${CMAKE_COMMAND} -DSIM=${sim} -DSCENARIO=config1-z -DRATE=25 -DEXPECT=pass
                 "-DARGS=--human-source;sensors;--sensor-dropout;1.0;2.5" -DPERSON_POLICY=1
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/out/config1-z-sensors-dropout
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_run.cmake)
add_test(NAME sim.config3.sensors_dropout_gives_reach_spheres
         COMMAND ${CMAKE_COMMAND} -DSIM=${sim} -DSCENARIO=config3 -DRATE=25 -DEXPECT=pass
                 "-DARGS=--human-source;sensors;--sensor-dropout;3.0;4.0" -DCONSERVATIVE_MIN=10
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/out/config3-sensors-dropout
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_run.cmake)
# The calibration is a step of its own: the board's commissioned heading
# (here the person calibrates facing +y, then turns to the script's start
# at t = 0), never the simulation's true yaw. The estimate stays within its
# bounds and the run passes; summary.json reports the calibration.
scenario_variant(config3-calibrated-at-90 config3 paper-c3-door-card "imu_suit: {calibration_heading_deg: 90}")
add_test(NAME sim.config3.sensors_calibrate_at_the_commissioned_heading
         COMMAND ${CMAKE_COMMAND} -DSIM=${sim} -DSCENARIO=${CMAKE_CURRENT_BINARY_DIR}/config3-calibrated-at-90.yaml
                 -DRATE=25 -DEXPECT=pass "-DARGS=--human-source;sensors" -DCALIBRATION_HEADING_DEG=90
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/out/config3-calibrated-at-90
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_run.cmake)
set_tests_properties(sim.config3.sensors_calibrate_at_the_commissioned_heading PROPERTIES LABELS sim)
# Even a board that trusts an empty scan after 40 ms keeps the arm: a
# dropout of the worn sensors is no_data, never empty (core/person_policy.hpp,
# classify: someone wears the suit and cannot be placed), so the person is
# kept and the cell stops. (Until 2026-12-21 the simulation reported the
# dropout as empty, and this board went through the arm. The negative
# control of trust_empty_scan is the laser occlusion below.)
scenario_variant(config1-z-trusting config1-z paper-c1-line-z "person_policy: {timeout_s: 0.04, trust_empty_scan: true}")
add_test(NAME sim.config1-z.sensors_dropout_is_never_empty_even_when_trusted
         COMMAND ${CMAKE_COMMAND} -DSIM=${sim} -DSCENARIO=${CMAKE_CURRENT_BINARY_DIR}/config1-z-trusting.yaml -DRATE=25
                 -DEXPECT=pass "-DARGS=--human-source;sensors;--sensor-dropout;1.0;2.5" -DPERSON_POLICY=1
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/out/config1-z-sensors-dropout-trusting
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_run.cmake)
set_tests_properties(sim.config1-z.sensors_dropout_person_is_kept sim.config3.sensors_dropout_gives_reach_spheres
                     sim.config1-z.sensors_dropout_is_never_empty_even_when_trusted PROPERTIES LABELS sim)
set_tests_properties(sim.config3.sensors_occluded_person_is_kept sim.config3.laser_occluded_person_is_kept
                     sim.config3.laser_occluded_trusting_empty_fails
                     PROPERTIES LABELS sim)
# A malformed scenario is refused with the file and the field named.
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/bad.yaml "name: bad\nboard:\n  path:\n    - {type: spline, to: [0, 0, 0], speed_mps: 1}\nhuman: {keyframes: [{t: 0, x: 2, y: 0}]}\n")
add_test(NAME sim.bad_scenario_is_refused
         COMMAND ${sim} --scenario ${CMAKE_CURRENT_BINARY_DIR}/bad.yaml --out ${CMAKE_CURRENT_BINARY_DIR}/out/bad)
set_tests_properties(sim.bad_scenario_is_refused sim.config1-y.zero_repulsion_fails sim.config3.stop_baseline_is_touched
                     PROPERTIES LABELS sim)
set_tests_properties(sim.bad_scenario_is_refused PROPERTIES
                     PASS_REGULAR_EXPRESSION "bad.yaml: board.path\\[0\\].type: 'spline' \\(line or arc\\)")
# A misspelt key is refused, never silently a default; so is a missing board
# file, and a board file's own error names that file and the field.
scenario_variant(config3-misspelt config3 paper-c3-door-card "person_polcy: {timeout_s: 2}")
add_test(NAME sim.misspelt_board_key_is_refused
         COMMAND ${sim} --scenario ${CMAKE_CURRENT_BINARY_DIR}/config3-misspelt.yaml --out ${CMAKE_CURRENT_BINARY_DIR}/out/misspelt)
set_tests_properties(sim.misspelt_board_key_is_refused PROPERTIES LABELS sim
                     PASS_REGULAR_EXPRESSION "config3-misspelt-board.yaml: person_polcy: unknown key")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/no-board.yaml "name: nb\nboard: no-such-cell\nhuman: {keyframes: [{t: 0, x: 2, y: 0}]}\n")
add_test(NAME sim.unknown_board_is_refused
         COMMAND ${sim} --scenario ${CMAKE_CURRENT_BINARY_DIR}/no-board.yaml --out ${CMAKE_CURRENT_BINARY_DIR}/out/nb)
set_tests_properties(sim.unknown_board_is_refused PROPERTIES LABELS sim
                     PASS_REGULAR_EXPRESSION "no-board.yaml: board: no board 'no-such-cell'")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/old-style.yaml "name: old\nboard: paper-c1-line-y\npath: []\nhuman: {keyframes: [{t: 0, x: 2, y: 0}]}\n")
add_test(NAME sim.cell_keys_in_a_scenario_are_refused
         COMMAND ${sim} --scenario ${CMAKE_CURRENT_BINARY_DIR}/old-style.yaml --out ${CMAKE_CURRENT_BINARY_DIR}/out/old)
set_tests_properties(sim.cell_keys_in_a_scenario_are_refused PROPERTIES LABELS sim
                     PASS_REGULAR_EXPRESSION "old-style.yaml: path: unknown key \\(the cell's keys")
# One person is `human:`, several `humans:`; not both, and no more than
# the cell's obstacle set holds.
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/both-keys.yaml "name: both\nboard: paper-c1-line-y\nhuman: {keyframes: [{t: 0, x: 2, y: 0}]}\nhumans: [{keyframes: [{t: 0, x: 2, y: 1}]}]\n")
add_test(NAME sim.human_and_humans_are_refused
         COMMAND ${sim} --scenario ${CMAKE_CURRENT_BINARY_DIR}/both-keys.yaml --out ${CMAKE_CURRENT_BINARY_DIR}/out/both)
set(seven "")
foreach(i RANGE 6)
  string(APPEND seven "  - {keyframes: [{t: 0, x: 2, y: ${i}}]}\n")
endforeach()
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/seven.yaml "name: seven\nboard: paper-c1-line-y\nhumans:\n${seven}")
add_test(NAME sim.too_many_humans_are_refused
         COMMAND ${sim} --scenario ${CMAKE_CURRENT_BINARY_DIR}/seven.yaml --out ${CMAKE_CURRENT_BINARY_DIR}/out/seven)
set_tests_properties(sim.human_and_humans_are_refused PROPERTIES LABELS sim
                     PASS_REGULAR_EXPRESSION "both-keys.yaml: human, humans: give one of them")
set_tests_properties(sim.too_many_humans_are_refused PROPERTIES LABELS sim
                     PASS_REGULAR_EXPRESSION "seven.yaml: humans: 7 people, the cell holds 6")
# The main job's plots (plot.py on the trace: it broke once, silently, when
# the trace gained a named column).
add_test(NAME sim.config3.plots
         COMMAND ${CMAKE_COMMAND} -DSIM=${sim} -DSCENARIO=config3 -DRATE=25
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/out/plots
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_plots.cmake)
set_tests_properties(sim.config3.plots PROPERTIES LABELS sim)
add_test(NAME sim.config3.deterministic
         COMMAND ${CMAKE_COMMAND} -DSIM=${sim} -DSCENARIO=config3 -DRATE=1000
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/out/determinism
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_deterministic.cmake)
set_tests_properties(sim.config3.deterministic PROPERTIES LABELS sim)
# The laser path is deterministic too: the simulation waits for each scan.
add_test(NAME sim.config3.laser_deterministic
         COMMAND ${CMAKE_COMMAND} -DSIM=${sim} -DSCENARIO=config3 -DRATE=25 "-DARGS=--human-source;laser"
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/out/determinism-laser
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_deterministic.cmake)
set_tests_properties(sim.config3.laser_deterministic PROPERTIES LABELS sim)
# The controller really runs on the laser estimate: with the scanner turned
# away (the person in its 90 deg blind sector), nobody is seen, the robot
# does not avoid, and config1-y's criteria fail.
scenario_variant(config1-y-blind-laser config1-y paper-c1-line-y "laser: {yaw_deg: 180}")
add_test(NAME sim.config1-y.blind_laser_fails
         COMMAND ${CMAKE_COMMAND} -DSIM=${sim} -DSCENARIO=${CMAKE_CURRENT_BINARY_DIR}/config1-y-blind-laser.yaml
                 -DRATE=25 -DEXPECT=fail "-DARGS=--human-source;laser"
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/out/blind-laser
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_run.cmake)
set_tests_properties(sim.config1-y.blind_laser_fails PROPERTIES LABELS sim)

# The replay page in a real browser (tests/replay_check.py): Debian's
# chromium, headless, through selenium. Skipped (never passed) without
# chromium. Once per commit: not in the sanitizer build.
if(NOT SIDESTEP_SANITIZE)
  add_test(NAME sim.replay.browser
           COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/replay_check.py $<TARGET_FILE:sidestep-sim>
                   ${CMAKE_CURRENT_BINARY_DIR}/../sidestep-replay ${CMAKE_CURRENT_BINARY_DIR}/out/replay)
  set_tests_properties(sim.replay.browser PROPERTIES LABELS sim SKIP_RETURN_CODE 77 TIMEOUT 300)
endif()
