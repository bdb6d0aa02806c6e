# One folder per device protocol.
add_subdirectory(sick_tim)
