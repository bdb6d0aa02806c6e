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

# RTTI: the client implements the robot seam.
sidestep_driver(kuka_fri SOURCES src/codec.cpp src/client.cpp ${_fri_gen}/fri.pb.c RTTI
  PRIVATE_INCLUDES ${_fri_gen} ${SIDESTEP_NANOPB_INCLUDE_DIR} ${SIDESTEP_ZLIB_INCLUDE_DIR}
  PRIVATE_LIBS ${SIDESTEP_NANOPB_LIBRARY} ${SIDESTEP_ZLIB_LIBRARY}
  EMULATOR emulator/emulator.cpp)
# The generated tables are nanopb's C, not ours: no project warnings on them.
set_source_files_properties(${_fri_gen}/fri.pb.c PROPERTIES COMPILE_OPTIONS "-w")

# The schema for other tools (the python3-protobuf cross-check compiles it with protoc).
set(SIDESTEP_FRI_PROTO ${CMAKE_CURRENT_SOURCE_DIR}/proto/fri.proto CACHE INTERNAL "")
