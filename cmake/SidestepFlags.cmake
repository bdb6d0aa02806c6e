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
