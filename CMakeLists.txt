cmake_minimum_required(VERSION 3.25)
project(tangle VERSION 0.1.0 DESCRIPTION "Mechanics of entangled fibrous materials" LANGUAGES CXX)

option(TANGLE_BUILD_TESTS "Build the doctest suites" ${PROJECT_IS_TOP_LEVEL})
option(TANGLE_BUILD_BENCH "Build the Google Benchmark suite" OFF)
option(TANGLE_BUILD_EXAMPLES "Build the example programs" ${PROJECT_IS_TOP_LEVEL})
option(TANGLE_INSTALL "Generate the install target" ${PROJECT_IS_TOP_LEVEL})
option(TANGLE_WITH_OPENMP "Run the assembly's loops on OpenMP threads where the compiler has it" ON)
option(TANGLE_WITH_MUMPS "Build the MUMPS solver (tangle/solver/mumps.hpp) where MUMPS is found" ON)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

file(GLOB_RECURSE tangle_headers CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/include/tangle/*.hpp")

add_library(tangle INTERFACE)
add_library(tangle::tangle ALIAS tangle)
target_compile_features(tangle INTERFACE cxx_std_20)
target_link_libraries(tangle INTERFACE Eigen3::Eigen)

# Threads (tangle/core/parallel.hpp): optional; without OpenMP every loop runs serially, with the
# same results.
set(TANGLE_OPENMP_FOUND OFF)
if(TANGLE_WITH_OPENMP)
  find_package(OpenMP COMPONENTS CXX)
  if(OpenMP_CXX_FOUND)
    target_link_libraries(tangle INTERFACE OpenMP::OpenMP_CXX)
    set(TANGLE_OPENMP_FOUND ON)
  else()
    message(STATUS "tangle: OpenMP not found, the library's loops run on one thread")
  endif()
endif()

# MUMPS (tangle/solver/mumps.hpp): optional, a separate target (tangle::mumps) that programs
# link to use it; the library itself never needs it.
set(TANGLE_MUMPS_FOUND OFF)
if(TANGLE_WITH_MUMPS)
  list(APPEND CMAKE_MODULE_PATH "${PROJECT_SOURCE_DIR}/cmake")
  find_package(MUMPS)
  if(MUMPS_FOUND)
    add_library(tangle_mumps INTERFACE)
    add_library(tangle::mumps ALIAS tangle_mumps)
    target_link_libraries(tangle_mumps INTERFACE tangle MUMPS::MUMPS)
    target_compile_definitions(tangle_mumps INTERFACE TANGLE_HAVE_MUMPS)
    set(TANGLE_MUMPS_FOUND ON)
  else()
    message(STATUS "tangle: MUMPS not found, the MUMPS solver is not built")
  endif()
endif()
target_sources(tangle INTERFACE
  FILE_SET HEADERS BASE_DIRS "${PROJECT_SOURCE_DIR}/include" FILES ${tangle_headers})

# Warnings for the project's own translation units only (tests, benches, examples), never on
# the library target itself, so that users' builds are not affected.
add_library(tangle_warnings INTERFACE)
target_compile_options(tangle_warnings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Werror>)

if(TANGLE_INSTALL)
  install(TARGETS tangle EXPORT tangleTargets FILE_SET HEADERS)
  install(EXPORT tangleTargets NAMESPACE tangle::
    DESTINATION "${CMAKE_INSTALL_DATADIR}/cmake/tangle")
  configure_package_config_file(cmake/tangleConfig.cmake.in
    "${PROJECT_BINARY_DIR}/tangleConfig.cmake"
    INSTALL_DESTINATION "${CMAKE_INSTALL_DATADIR}/cmake/tangle")
  write_basic_package_version_file("${PROJECT_BINARY_DIR}/tangleConfigVersion.cmake"
    COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
  install(FILES "${PROJECT_BINARY_DIR}/tangleConfig.cmake"
    "${PROJECT_BINARY_DIR}/tangleConfigVersion.cmake"
    DESTINATION "${CMAKE_INSTALL_DATADIR}/cmake/tangle")
endif()

if(TANGLE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TANGLE_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(TANGLE_BUILD_BENCH)
  add_subdirectory(bench)
endif()
