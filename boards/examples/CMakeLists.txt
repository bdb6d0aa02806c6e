# Numbered runnable examples. Each is a small host program that uses the core
# the way a board does; ctest runs every one of them (label "example").
foreach(example 01_point_obstacle 02_closest_pair 03_custom_robot 04_cell_1khz)
  add_executable(${example} ${example}.cpp)
  target_link_libraries(${example} PRIVATE sidestep::core)
  sidestep_warnings(${example})
  sidestep_sanitize(${example})
  if(SIDESTEP_BUILD_TESTS)
    add_test(NAME example.${example} COMMAND ${example})
    set_tests_properties(example.${example} PROPERTIES LABELS example)
  endif()
endforeach()
