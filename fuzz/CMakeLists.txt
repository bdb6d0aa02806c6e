# libFuzzer targets; clang only (the "fuzz" preset selects clang++-14).
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "SIDESTEP_BUILD_FUZZ needs clang (use the fuzz preset)")
endif()
foreach(target capsule_distance control_step)
  add_executable(fuzz_${target} ${target}.cpp)
  target_link_libraries(fuzz_${target} PRIVATE sidestep::core)
  target_include_directories(fuzz_${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                                                     ${PROJECT_SOURCE_DIR}/tests)
  # The core is compiled into the target (no extern templates) so the
  # fuzzer's coverage instrumentation and the sanitizers see all of it.
  target_compile_definitions(fuzz_${target} PRIVATE SIDESTEP_NO_EXTERN_TEMPLATES)
  target_compile_options(fuzz_${target} PRIVATE
    -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  sidestep_warnings(fuzz_${target})
endforeach()
