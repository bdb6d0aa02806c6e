# One folder per device protocol, plus common/: what every driver shares
# (header only: the hex formatter and parser).
add_library(sidestep_drivers_common INTERFACE)
add_library(sidestep::drivers_common ALIAS sidestep_drivers_common)
target_include_directories(sidestep_drivers_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/common/include)
target_compile_features(sidestep_drivers_common INTERFACE cxx_std_20)

add_subdirectory(sick_tim)
add_subdirectory(kuka_fri)
add_subdirectory(kuka_kst)
add_subdirectory(canopen)
add_subdirectory(xsens_xbus)
add_subdirectory(technaid_can)
add_subdirectory(xsens_mti_can)
add_subdirectory(polhemus_liberty)
