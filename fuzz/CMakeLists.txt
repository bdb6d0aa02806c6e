# libFuzzer targets; clang only (the "fuzz" preset selects clang++-14).
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "SIDESTEP_BUILD_FUZZ needs clang (use the fuzz preset)")
endif()

# sidestep_fuzz(<name> <main.cpp> [SOURCES <src>...] [INCLUDES <dir>...]
#               [LIBS <lib>...] [DEFINES <def>...] [OPTIONS <flag>...])
# One libFuzzer target fuzz_<name>, with ASan and UBSan (no recovery).
# SOURCES are the code under test compiled into the target, instrumented,
# so that the fuzzer sees its coverage; a target may instead link a driver
# library (sidestep::<folder>), which is then instrumented for coverage and
# the sanitizers itself.
function(sidestep_fuzz name main)
  cmake_parse_arguments(F "" "" "SOURCES;INCLUDES;LIBS;DEFINES;OPTIONS" ${ARGN})
  add_executable(fuzz_${name} ${main} ${F_SOURCES})
  set_property(GLOBAL APPEND PROPERTY SIDESTEP_FUZZ_TARGETS ${name})
  target_include_directories(fuzz_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${F_INCLUDES})
  target_link_libraries(fuzz_${name} PRIVATE ${F_LIBS})
  target_compile_definitions(fuzz_${name} PRIVATE ${F_DEFINES})
  target_compile_options(fuzz_${name} PRIVATE ${F_OPTIONS}
    -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  sidestep_warnings(fuzz_${name})
  foreach(lib ${F_LIBS})
    if(lib MATCHES "^sidestep::")
      get_target_property(real ${lib} ALIASED_TARGET)
      target_compile_options(${real} PRIVATE -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
    endif()
  endforeach()
endfunction()

set(_src ${PROJECT_SOURCE_DIR})
set(_hal_inc ${_src}/hal/include)
set(_common_inc ${_src}/drivers/common/include)

# The core: compiled into the target (no extern templates) so the fuzzer's
# coverage instrumentation and the sanitizers see all of it; so the target
# takes the core's headers and flags (-ffp-contract=off, core/CMakeLists.txt),
# not its library (whose uninstrumented float and double instantiations it
# would not use: a minute and a half of CPU in this build).
foreach(target capsule_distance batch_distance control_step cell_people body_estimate supervisor_gate)
  sidestep_fuzz(${target} ${target}.cpp INCLUDES ${_src}/core/include ${_src}/tests LIBS Eigen3::Eigen
                DEFINES SIDESTEP_NO_EXTERN_TEMPLATES OPTIONS -ffp-contract=off)
endforeach()

# SICK TiM: both CoLa deframers and the LMDscandata parser.
set(_sick ${_src}/drivers/sick_tim/src/cola.cpp ${_src}/drivers/sick_tim/src/lmdscandata.cpp)
set(_sick_inc ${_src}/drivers/sick_tim/include ${_common_inc})
sidestep_fuzz(cola_a_deframer cola_deframer.cpp SOURCES ${_sick} INCLUDES ${_sick_inc} DEFINES SIDESTEP_FUZZ_COLA=Cola::a)
sidestep_fuzz(cola_b_deframer cola_deframer.cpp SOURCES ${_sick} INCLUDES ${_sick_inc} DEFINES SIDESTEP_FUZZ_COLA=Cola::b)
sidestep_fuzz(lmdscandata lmdscandata.cpp SOURCES ${_sick} INCLUDES ${_sick_inc})

# CAN: candump log lines, the log reader and the CANopen decoder.
sidestep_fuzz(can_frames can_frames.cpp
  SOURCES ${_src}/hal/src/can_bus.cpp ${_src}/hal/src/can_log.cpp ${_src}/drivers/canopen/src/canopen.cpp
  INCLUDES ${_hal_inc} ${_src}/drivers/canopen/include)
# CANopen master: the heartbeat consumer and SDO client on a loopback bus.
sidestep_fuzz(canopen_session canopen_session.cpp
  SOURCES ${_src}/drivers/canopen/src/canopen.cpp ${_src}/drivers/canopen/src/session.cpp ${_src}/hal/src/can_bus.cpp
  INCLUDES ${_src}/drivers/canopen/include ${_hal_inc} ${_common_inc})
# Flexi Soft FX0-GCAN: the cell's gateway master on a loopback bus.
sidestep_fuzz(flexisoft_gcan flexisoft_gcan.cpp
  SOURCES ${_src}/drivers/canopen/src/canopen.cpp ${_src}/drivers/canopen/src/session.cpp ${_src}/hal/src/can_bus.cpp
          ${_src}/drivers/flexisoft_gcan/src/gateway.cpp ${_src}/drivers/flexisoft_gcan/src/session.cpp
  INCLUDES ${_src}/drivers/canopen/include ${_src}/drivers/flexisoft_gcan/include ${_hal_inc} ${_common_inc})
# Xsens Xbus: the deframer and the message parsers.
sidestep_fuzz(xbus xbus.cpp SOURCES ${_src}/drivers/xsens_xbus/src/xbus.cpp
  INCLUDES ${_src}/drivers/xsens_xbus/include ${_hal_inc} ${_common_inc})
# Technaid Tech-IMU: the codec and the session on a loopback bus.
sidestep_fuzz(technaid technaid.cpp
  SOURCES ${_src}/drivers/technaid_can/src/techimu.cpp ${_src}/drivers/technaid_can/src/session.cpp
          ${_src}/hal/src/can_bus.cpp
  INCLUDES ${_src}/drivers/technaid_can/include ${_common_inc} ${_hal_inc})
# Xsens MTi-600 CAN output: the decoder, assembler and session on a loopback bus.
sidestep_fuzz(mti_can mti_can.cpp SOURCES ${_src}/drivers/xsens_mti_can/src/mti_can.cpp ${_src}/hal/src/can_bus.cpp
  INCLUDES ${_src}/drivers/xsens_mti_can/include ${_common_inc} ${_hal_inc})
# Polhemus Liberty: the deframer, record parser and command reader.
sidestep_fuzz(liberty liberty.cpp SOURCES ${_src}/drivers/polhemus_liberty/src/liberty.cpp
  INCLUDES ${_src}/drivers/polhemus_liberty/include ${_common_inc})
# The robot links' parsers link their driver libraries (instrumented in this
# preset); Debian's nanopb runtime under the FRI decoder is not.
sidestep_fuzz(fri_monitoring fri_monitoring.cpp LIBS sidestep::kuka_fri)  # the monitoring-message decoder
sidestep_fuzz(kst_reply kst_reply.cpp LIBS sidestep::kuka_kst)             # the reply parser and line grammar

# The list fuzz/run.sh runs (one name per line), so that a new target is
# fuzzed without editing the script.
get_property(_targets GLOBAL PROPERTY SIDESTEP_FUZZ_TARGETS)
list(JOIN _targets "\n" _lines)
file(WRITE ${PROJECT_BINARY_DIR}/fuzz_targets.txt "${_lines}\n")
