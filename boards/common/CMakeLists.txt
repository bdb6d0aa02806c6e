# boards/common: what every board shares: the board description and its
# loader (yaml-cpp). Built for every preset, since the industrial-PC cell
# reads the same files. Cross builds link yaml-cpp statically, so the target
# needs no yaml-cpp of its own: x86_64-ipc takes the host's libyaml-cpp.a,
# aarch64 the arm64 one from the overlay that tests/deps.sh unpacks
# (toolchains/aarch64-linux-gnu.cmake).
if(CMAKE_CROSSCOMPILING)
  find_path(SIDESTEP_YAML_CPP_INCLUDE_DIR yaml-cpp/yaml.h REQUIRED)
  find_library(SIDESTEP_YAML_CPP_LIBRARY NAMES libyaml-cpp.a REQUIRED)
  add_library(sidestep_yaml_cpp STATIC IMPORTED GLOBAL)
  set_target_properties(sidestep_yaml_cpp PROPERTIES IMPORTED_LOCATION ${SIDESTEP_YAML_CPP_LIBRARY}
                                                     INTERFACE_INCLUDE_DIRECTORIES ${SIDESTEP_YAML_CPP_INCLUDE_DIR})
  add_library(sidestep::yaml_cpp ALIAS sidestep_yaml_cpp)
else()
  find_package(yaml-cpp REQUIRED)
  set_target_properties(yaml-cpp PROPERTIES IMPORTED_GLOBAL TRUE)
  add_library(sidestep::yaml_cpp ALIAS yaml-cpp)
endif()
message(STATUS "sidestep: yaml-cpp for the board loader: ${SIDESTEP_YAML_CPP_LIBRARY}${yaml-cpp_DIR}")

add_library(sidestep_board STATIC src/board.cpp src/devices.cpp)
add_library(sidestep::board ALIAS sidestep_board)
target_include_directories(sidestep_board PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sidestep_board PUBLIC sidestep::core sidestep::drivers_common sidestep::flexisoft_gcan PRIVATE sidestep::yaml_cpp sidestep::cli)
target_compile_definitions(sidestep_board PRIVATE SIDESTEP_CELLS_DIR="${PROJECT_SOURCE_DIR}/boards/cells"
                                                  SIDESTEP_INSTALLED_CELLS_DIR="${CMAKE_INSTALL_FULL_DATADIR}/sidestep/cells")
sidestep_warnings(sidestep_board)
sidestep_sanitize(sidestep_board)

# The command-line kit of every program (exit codes, parsing, HOST:PORT,
# signals, JSON lines). CLI11 and nlohmann-json are header-only: the host
# copies serve every target.
find_package(CLI11 REQUIRED NO_CMAKE_FIND_ROOT_PATH)
find_package(nlohmann_json 3 REQUIRED NO_CMAKE_FIND_ROOT_PATH)
add_library(sidestep_cli STATIC src/cli.cpp)
add_library(sidestep::cli ALIAS sidestep_cli)
target_include_directories(sidestep_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sidestep_cli PUBLIC CLI11::CLI11 nlohmann_json::nlohmann_json)
sidestep_cli_source(src/cli.cpp)
sidestep_warnings(sidestep_cli)
sidestep_sanitize(sidestep_cli)

# The person sources every cell wires (the laser people, the IMU suit, the
# six-degree-of-freedom tracker): the drivers' samples into the core's
# estimators, and one report rule.
add_library(sidestep_person_sources STATIC src/person_sources.cpp)
add_library(sidestep::person_sources ALIAS sidestep_person_sources)
target_include_directories(sidestep_person_sources PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sidestep_person_sources PUBLIC sidestep::core
                      PRIVATE sidestep::technaid_can sidestep::xsens_xbus sidestep::polhemus_liberty)
sidestep_warnings(sidestep_person_sources)
sidestep_sanitize(sidestep_person_sources)
