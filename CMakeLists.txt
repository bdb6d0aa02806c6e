cmake_minimum_required(VERSION 3.25)
project(sidestep VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "On-line collision avoidance for collaborative robot arms")

# Flags live on targets (see sidestep_warnings); nothing is set directory-wide
# except the language standard.
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(SIDESTEP_BUILD_TESTS "Build the GoogleTest suite" ${PROJECT_IS_TOP_LEVEL})
option(SIDESTEP_BUILD_EXAMPLES "Build the numbered examples" ${PROJECT_IS_TOP_LEVEL})
option(SIDESTEP_SANITIZE "Build everything with ASan + UBSan" OFF)
option(SIDESTEP_BUILD_FUZZ "Build the libFuzzer targets (clang)" OFF)
option(SIDESTEP_BUILD_BENCHMARKS "Build the benchmarks (Google Benchmark, FCL, KDL)" OFF)
option(SIDESTEP_BUILD_TOOLS "Build the commissioning tools (sidestep-scan, sidestep-robot, sidestep-imu)" ON)
# The cell's explicit instantiations (both scalars) are compiled under the
# core's flags as a check; nothing links them (users instantiate the cell
# implicitly). The sanitizer build in tests/run.sh leaves them out: they are
# the core's largest translation units, a minute of its compile time, and
# every other preset compiles them.
option(SIDESTEP_CORE_CELL_CHECK "Compile the cell's explicit instantiations under the core's flags" ON)
option(SIDESTEP_CORE_FLOAT "Build the core's float configuration and its tests" ON)

include(cmake/SidestepFlags.cmake)
include(cmake/SidestepCcache.cmake)
include(GNUInstallDirs)

# Before any add_test in a subdirectory (the examples register theirs too).
if(SIDESTEP_BUILD_TESTS)
  enable_testing()
endif()

# Eigen: header only. In a cross build the host's /usr/include copy is the one
# to use, so the find-root redirection is switched off for it.
find_package(Eigen3 3.4 REQUIRED NO_MODULE NO_CMAKE_FIND_ROOT_PATH)

add_subdirectory(core)
add_subdirectory(hal)
add_subdirectory(drivers)
# The timing tool measures the optimised builds; its test does not run
# under the sanitizers, so the sanitizer build leaves it out.
if(NOT SIDESTEP_SANITIZE)
  add_subdirectory(boards/timing)
endif()
add_subdirectory(boards/tools)
add_subdirectory(boards/common)
add_subdirectory(boards/cell)
add_subdirectory(boards/sim)  # on a cross build: only the scan scene renderer

if(SIDESTEP_BUILD_EXAMPLES)
  add_subdirectory(boards/examples)
endif()

if(SIDESTEP_BUILD_BENCHMARKS)
  add_subdirectory(tests/benchmark)
endif()

if(SIDESTEP_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()

if(SIDESTEP_BUILD_TESTS)
  add_subdirectory(tests)
endif()

# --- install and package config: find_package(sidestep) -> sidestep::core ---
include(CMakePackageConfigHelpers)
install(TARGETS sidestep_core EXPORT sidestepTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY core/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT sidestepTargets NAMESPACE sidestep::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/sidestep)
configure_package_config_file(cmake/sidestepConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/sidestepConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/sidestep)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/sidestepConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/sidestepConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/sidestepConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/sidestep)

# --- the cell's Debian package (docs/cell.md, "On the industrial PC") ---
# `cpack` in a built x86_64-ipc or aarch64 tree makes sidestep-cell_VERSION_
# {amd64,arm64}.deb: the programs (component `cell`), the shipped boards in
# share/sidestep/cells, and the systemd unit. Cross builds link yaml-cpp
# statically: the package needs only the C and C++ runtimes.
install(FILES boards/cell/sidestep-cell@.service DESTINATION lib/systemd/system COMPONENT cell)
install(DIRECTORY boards/cells/ DESTINATION ${CMAKE_INSTALL_DATADIR}/sidestep/cells COMPONENT cell
        FILES_MATCHING PATTERN "*.yaml")
install(FILES docs/cell.md README.md DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/sidestep-cell COMPONENT cell)
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME sidestep)
set(CPACK_PACKAGE_VENDOR "sidestep")
set(CPACK_PACKAGE_CONTACT "sidestep maintainers <sidestep@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "sidestep-cell: a collaborative robot that bends its path around people")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL cell)
set(CPACK_DEBIAN_CELL_PACKAGE_NAME sidestep-cell)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "aarch64|arm64")
  set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE arm64)
else()
  set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE amd64)
endif()
set(CPACK_DEBIAN_CELL_PACKAGE_DEPENDS "libc6 (>= 2.36), libstdc++6 (>= 12), libgcc-s1")
if(NOT CMAKE_CROSSCOMPILING)
  string(APPEND CPACK_DEBIAN_CELL_PACKAGE_DEPENDS ", libyaml-cpp0.7")
endif()
include(CPack)

