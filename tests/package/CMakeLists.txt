# A downstream project: finds the installed package and links sidestep::core.
cmake_minimum_required(VERSION 3.25)
project(sidestep_consumer LANGUAGES CXX)
find_package(sidestep 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE sidestep::core)
