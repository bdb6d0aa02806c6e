# KUKA FRI (Fast Robot Interface) client, UDP 30200, FRI 1.x to 2.7.
# The protobuf schema proto/fri.proto is compiled at build time by Debian's
# nanopb generator (static sizes, no heap) and linked with Debian's nanopb
# runtime (libnanopb-dev); FRI 2.7's CRC-32 is zlib's. Both are linked
# statically, so a cross-built board needs neither on the industrial PC
# (aarch64: Debian's arm64 packages in the overlay of tests/deps.sh).
find_program(SIDESTEP_NANOPB_GENERATOR NAMES nanopb_generator nanopb_generator.py REQUIRED)
find_path(SIDESTEP_NANOPB_INCLUDE_DIR pb_decode.h REQUIRED)
find_library(SIDESTEP_NANOPB_LIBRARY NAMES libprotobuf-nanopb.a protobuf-nanopb REQUIRED)
find_library(SIDESTEP_ZLIB_LIBRARY NAMES libz.a z REQUIRED)
find_path(SIDESTEP_ZLIB_INCLUDE_DIR zlib.h REQUIRED)
message(STATUS "sidestep: nanopb ${SIDESTEP_NANOPB_LIBRARY}, zlib ${SIDESTEP_ZLIB_LIBRARY}")

# (Outside any drivers/ path, so that clang-tidy's header filter skips nanopb's output.)
set(_fri_gen ${PROJECT_BINARY_DIR}/generated/kuka_fri)
add_custom_command(
  OUTPUT ${_fri_gen}/fri.pb.c ${_fri_gen}/fri.pb.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_fri_gen}
  COMMAND ${SIDESTEP_NANOPB_GENERATOR} -q -I ${CMAKE_CURRENT_SOURCE_DIR}/proto -D ${_fri_gen}
          ${CMAKE_CURRENT_SOURCE_DIR}/proto/fri.proto
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/proto/fri.proto ${CMAKE_CURRENT_SOURCE_DIR}/proto/fri.options
  COMMENT "nanopb: fri.proto"
  VERBATIM)

add_library(sidestep_kuka_fri STATIC src/codec.cpp src/client.cpp ${_fri_gen}/fri.pb.c)
add_library(sidestep::kuka_fri ALIAS sidestep_kuka_fri)
target_include_directories(sidestep_kuka_fri PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                           PRIVATE ${_fri_gen} ${SIDESTEP_NANOPB_INCLUDE_DIR} ${SIDESTEP_ZLIB_INCLUDE_DIR})
target_link_libraries(sidestep_kuka_fri PUBLIC sidestep::hal sidestep::drivers_common PRIVATE ${SIDESTEP_NANOPB_LIBRARY} ${SIDESTEP_ZLIB_LIBRARY})
# No exceptions. RTTI stays, as in hal: the client implements the polymorphic
# robot seam, which RTTI-enabled boards and tests use.
target_compile_options(sidestep_kuka_fri PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-fno-exceptions>)
sidestep_warnings(sidestep_kuka_fri)
sidestep_sanitize(sidestep_kuka_fri)
if(SIDESTEP_BUILD_FUZZ)
  # The fuzz targets link this library: instrument it for their coverage.
  target_compile_options(sidestep_kuka_fri PRIVATE -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
endif()
# The generated tables are nanopb's C, not ours: no project warnings on them.
set_source_files_properties(${_fri_gen}/fri.pb.c PROPERTIES COMPILE_OPTIONS "-w")

# The robot side on loopback (tests, the simulation, the tool's tests).
add_library(sidestep_kuka_fri_emulator STATIC emulator/emulator.cpp)
add_library(sidestep::kuka_fri_emulator ALIAS sidestep_kuka_fri_emulator)
# Included as "kuka_fri/emulator/emulator.hpp" (every driver has an emulator.hpp).
target_include_directories(sidestep_kuka_fri_emulator PUBLIC ${PROJECT_SOURCE_DIR}/drivers)
target_link_libraries(sidestep_kuka_fri_emulator PUBLIC sidestep::kuka_fri)
sidestep_warnings(sidestep_kuka_fri_emulator)
sidestep_sanitize(sidestep_kuka_fri_emulator)

# The schema for other tools (the python3-protobuf cross-check compiles it with protoc).
set(SIDESTEP_FRI_PROTO ${CMAKE_CURRENT_SOURCE_DIR}/proto/fri.proto CACHE INTERNAL "")
