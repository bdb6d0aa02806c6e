# boards/cell: sidestep-cell, the program that runs a real cell on the
# industrial PC (cell_runtime.hpp). Built for every preset (it is what the
# x86_64-ipc and aarch64 builds ship). It links the allocation counter:
# summary.json reports the RT thread's heap allocations, which must be 0.
find_package(CLI11 REQUIRED NO_CMAKE_FIND_ROOT_PATH)
find_package(nlohmann_json 3 REQUIRED NO_CMAKE_FIND_ROOT_PATH)
add_executable(sidestep-cell main.cpp cell_runtime.cpp)
sidestep_cli_source(main.cpp)
target_link_libraries(sidestep-cell PRIVATE sidestep::core sidestep::hal sidestep::board sidestep::person_sources
                                            sidestep::cli sidestep::sick_tim sidestep::kuka_fri sidestep::kuka_kst sidestep::polhemus_liberty
                                            sidestep::technaid_can sidestep::xsens_xbus sidestep::flexisoft_gcan
                                            sidestep::alloc_counter nlohmann_json::nlohmann_json)
sidestep_warnings(sidestep-cell)
sidestep_sanitize(sidestep-cell)
install(TARGETS sidestep-cell RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT cell)
