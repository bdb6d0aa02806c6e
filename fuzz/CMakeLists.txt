# libFuzzer targets; clang only (the "fuzz" preset selects clang++-14).
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "SIDESTEP_BUILD_FUZZ needs clang (use the fuzz preset)")
endif()
foreach(target capsule_distance batch_distance control_step cell_people body_estimate)
  add_executable(fuzz_${target} ${target}.cpp)
  # The core is compiled into the target (no extern templates) so the
  # fuzzer's coverage instrumentation and the sanitizers see all of it; so
  # the target takes the core's headers and flags, not its library (whose
  # uninstrumented float and double instantiations it would not use: a
  # minute and a half of CPU in this build).
  target_link_libraries(fuzz_${target} PRIVATE Eigen3::Eigen)
  target_include_directories(fuzz_${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/core/include
                                                     ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(fuzz_${target} PRIVATE SIDESTEP_NO_EXTERN_TEMPLATES)
  target_compile_options(fuzz_${target} PRIVATE -ffp-contract=off)  # as the core's (core/CMakeLists.txt)
  target_compile_options(fuzz_${target} PRIVATE
    -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  sidestep_warnings(fuzz_${target})
endforeach()

# The SICK TiM framing and parser: both deframers and the LMDscandata parser.
foreach(target cola_a_deframer cola_b_deframer lmdscandata)
  if(target STREQUAL lmdscandata)
    set(main lmdscandata.cpp)
  else()
    set(main cola_deframer.cpp)
  endif()
  # The driver's sources are compiled into the target, instrumented, so
  # that the fuzzer sees their coverage (the library itself is not).
  add_executable(fuzz_${target} ${main}
    ${PROJECT_SOURCE_DIR}/drivers/sick_tim/src/cola.cpp
    ${PROJECT_SOURCE_DIR}/drivers/sick_tim/src/lmdscandata.cpp)
  target_include_directories(fuzz_${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                                                     ${PROJECT_SOURCE_DIR}/drivers/sick_tim/include)
  target_link_libraries(fuzz_${target} PRIVATE sidestep::drivers_common)  # header only: the hex codec
  target_compile_options(fuzz_${target} PRIVATE
    -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  sidestep_warnings(fuzz_${target})
endforeach()
target_compile_definitions(fuzz_cola_a_deframer PRIVATE SIDESTEP_FUZZ_COLA=Cola::a)
target_compile_definitions(fuzz_cola_b_deframer PRIVATE SIDESTEP_FUZZ_COLA=Cola::b)

# The robot links' parsers: each target links its driver library, which this
# preset instruments (drivers/kuka_*/CMakeLists.txt); Debian's nanopb runtime
# under the FRI decoder is not instrumented.
function(sidestep_fuzz_driver target library)
  add_executable(fuzz_${target} ${target}.cpp)
  target_link_libraries(fuzz_${target} PRIVATE ${library})
  target_compile_options(fuzz_${target} PRIVATE
    -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  sidestep_warnings(fuzz_${target})
endfunction()
# CAN: candump log lines, the log reader and the CANopen decoder; their
# sources are compiled into the target, instrumented.
add_executable(fuzz_can_frames can_frames.cpp
  ${PROJECT_SOURCE_DIR}/hal/src/can_bus.cpp
  ${PROJECT_SOURCE_DIR}/hal/src/can_log.cpp
  ${PROJECT_SOURCE_DIR}/drivers/canopen/src/canopen.cpp)
target_include_directories(fuzz_can_frames PRIVATE ${PROJECT_SOURCE_DIR}/hal/include
                                                   ${PROJECT_SOURCE_DIR}/drivers/canopen/include)
target_compile_options(fuzz_can_frames PRIVATE
  -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
target_link_options(fuzz_can_frames PRIVATE -fsanitize=fuzzer,address,undefined)
sidestep_warnings(fuzz_can_frames)
# Xsens Xbus: the deframer and the message parsers (driver sources instrumented).
add_executable(fuzz_xbus xbus.cpp ${PROJECT_SOURCE_DIR}/drivers/xsens_xbus/src/xbus.cpp)
target_include_directories(fuzz_xbus PRIVATE ${PROJECT_SOURCE_DIR}/drivers/xsens_xbus/include
                                             ${PROJECT_SOURCE_DIR}/hal/include)
target_compile_options(fuzz_xbus PRIVATE
  -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
target_link_options(fuzz_xbus PRIVATE -fsanitize=fuzzer,address,undefined)
sidestep_warnings(fuzz_xbus)
# Technaid Tech-IMU: the codec and the session on a loopback bus (driver
# and loopback sources instrumented).
add_executable(fuzz_technaid technaid.cpp
  ${PROJECT_SOURCE_DIR}/drivers/technaid_can/src/techimu.cpp
  ${PROJECT_SOURCE_DIR}/drivers/technaid_can/src/session.cpp
  ${PROJECT_SOURCE_DIR}/hal/src/can_bus.cpp)
target_include_directories(fuzz_technaid PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                                                 ${PROJECT_SOURCE_DIR}/drivers/technaid_can/include
                                                 ${PROJECT_SOURCE_DIR}/drivers/common/include
                                                 ${PROJECT_SOURCE_DIR}/hal/include)
target_compile_options(fuzz_technaid PRIVATE
  -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
target_link_options(fuzz_technaid PRIVATE -fsanitize=fuzzer,address,undefined)
sidestep_warnings(fuzz_technaid)
# Xsens MTi-600 CAN output: the decoder, assembler and session on a loopback bus.
add_executable(fuzz_mti_can mti_can.cpp
  ${PROJECT_SOURCE_DIR}/drivers/xsens_mti_can/src/mti_can.cpp
  ${PROJECT_SOURCE_DIR}/hal/src/can_bus.cpp)
target_include_directories(fuzz_mti_can PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                                                ${PROJECT_SOURCE_DIR}/drivers/xsens_mti_can/include
                                                ${PROJECT_SOURCE_DIR}/drivers/common/include
                                                ${PROJECT_SOURCE_DIR}/hal/include)
target_compile_options(fuzz_mti_can PRIVATE
  -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
target_link_options(fuzz_mti_can PRIVATE -fsanitize=fuzzer,address,undefined)
sidestep_warnings(fuzz_mti_can)
# CANopen master: the heartbeat consumer and SDO client on a loopback bus.
add_executable(fuzz_canopen_session canopen_session.cpp
  ${PROJECT_SOURCE_DIR}/drivers/canopen/src/canopen.cpp
  ${PROJECT_SOURCE_DIR}/drivers/canopen/src/session.cpp
  ${PROJECT_SOURCE_DIR}/hal/src/can_bus.cpp)
target_include_directories(fuzz_canopen_session PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                                                        ${PROJECT_SOURCE_DIR}/drivers/canopen/include
                                                        ${PROJECT_SOURCE_DIR}/hal/include)
target_compile_options(fuzz_canopen_session PRIVATE
  -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
target_link_options(fuzz_canopen_session PRIVATE -fsanitize=fuzzer,address,undefined)
sidestep_warnings(fuzz_canopen_session)
# Polhemus Liberty: the deframer, record parser and command reader (driver source instrumented).
add_executable(fuzz_liberty liberty.cpp ${PROJECT_SOURCE_DIR}/drivers/polhemus_liberty/src/liberty.cpp)
target_include_directories(fuzz_liberty PRIVATE ${PROJECT_SOURCE_DIR}/drivers/polhemus_liberty/include)
target_compile_options(fuzz_liberty PRIVATE
  -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
target_link_options(fuzz_liberty PRIVATE -fsanitize=fuzzer,address,undefined)
sidestep_warnings(fuzz_liberty)
sidestep_fuzz_driver(fri_monitoring sidestep::kuka_fri)  # the FRI monitoring-message decoder
sidestep_fuzz_driver(kst_reply sidestep::kuka_kst)       # the KST reply parser and line grammar
