# A consumer project: finds the installed tangle and builds against it.
cmake_minimum_required(VERSION 3.25)
project(tangle_consumer LANGUAGES CXX)
find_package(tangle 0.1 REQUIRED)
add_executable(tangle_consumer main.cpp)
target_link_libraries(tangle_consumer PRIVATE tangle::tangle)
