# boards/common: what every board shares: the board description and its
# loader (yaml-cpp). Host builds only for now: Debian's yaml-cpp for arm64
# needs a multiarch sysroot that the cross presets do not set up yet.
if(CMAKE_CROSSCOMPILING)
  return()
endif()
find_package(yaml-cpp REQUIRED)
add_library(sidestep_board STATIC src/board.cpp)
add_library(sidestep::board ALIAS sidestep_board)
target_include_directories(sidestep_board PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sidestep_board PUBLIC sidestep::core PRIVATE yaml-cpp)
target_compile_definitions(sidestep_board PRIVATE SIDESTEP_CELLS_DIR="${PROJECT_SOURCE_DIR}/boards/cells")
sidestep_warnings(sidestep_board)
sidestep_sanitize(sidestep_board)
