# Per-target flag helpers. Nothing here touches directory-wide flags.

# Warnings every project target gets.
function(sidestep_warnings target)
  target_compile_options(${target} PRIVATE
    -Wall -Wextra -Wshadow -Wdouble-promotion -Werror=unused-result $<$<COMPILE_LANGUAGE:CXX>:-Wnon-virtual-dtor>)
endfunction()

# ASan + UBSan for the debug preset: every executable and library of the
# project calls this, so the whole binary is instrumented.
function(sidestep_sanitize target)
  if(SIDESTEP_SANITIZE)
    target_compile_options(${target} PRIVATE
      -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
endfunction()

# The sanitizer build's loops at -O1 whatever its build type's flags (the
# test command builds the rest at -Og, a third less compile time): the core
# and the simulation, whose speed is the sanitizer ctest's.
function(sidestep_sanitize_optimised target)
  if(SIDESTEP_SANITIZE)
    target_compile_options(${target} PRIVATE -O1)
  endif()
endfunction()

# A command-line front end (CLI11 and nlohmann-json, header-only) compiles
# at -O0 in the sanitizer build: their instantiations under ASan + UBSan at
# -O1 cost about 13 s of CPU more per file. Only for files whose hot paths
# live in libraries (the loops that run in real time stay optimised).
function(sidestep_cli_source)
  if(SIDESTEP_SANITIZE)
    set_source_files_properties(${ARGN} DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR} PROPERTIES COMPILE_OPTIONS -O0)
  endif()
endfunction()
