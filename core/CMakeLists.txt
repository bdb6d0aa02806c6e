# sidestep::core: the algorithms. Header templates plus the shipped
# instantiations (double and float, 7 joints), built without exceptions or
# RTTI. Deterministic floating point: no FMA contraction anywhere the core's
# code is compiled, hence PUBLIC.
add_library(sidestep_core STATIC src/instantiate_double.cpp)
if(SIDESTEP_CORE_FLOAT)
  target_sources(sidestep_core PRIVATE src/instantiate_float.cpp)
else()
  # Without the float configuration (tests/run.sh: the sanitizer build, where
  # it cost a minute of compile for one test; the shipped builds run the
  # float tests): its code does not build, and its tests leave it out.
  target_compile_definitions(sidestep_core PUBLIC SIDESTEP_CORE_NO_FLOAT)
endif()
# The cell's explicit instantiations: a compile check, nothing links them.
if(SIDESTEP_CORE_CELL_CHECK)
  target_sources(sidestep_core PRIVATE src/instantiate_cell_double.cpp)
  if(SIDESTEP_CORE_FLOAT)
    target_sources(sidestep_core PRIVATE src/instantiate_cell_float.cpp)
  endif()
endif()
add_library(sidestep::core ALIAS sidestep_core)
set_target_properties(sidestep_core PROPERTIES EXPORT_NAME core)
target_include_directories(sidestep_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(sidestep_core PUBLIC Eigen3::Eigen)
target_compile_features(sidestep_core PUBLIC cxx_std_20)
target_compile_options(sidestep_core
  PUBLIC -ffp-contract=off
  PRIVATE -fno-exceptions -fno-rtti)
sidestep_warnings(sidestep_core)
sidestep_sanitize(sidestep_core)
sidestep_sanitize_optimised(sidestep_core)
