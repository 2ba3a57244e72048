find_package(doctest 2.4 REQUIRED)
include(doctest)

file(GLOB_RECURSE tangle_test_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.test.cpp")
add_executable(tangle_tests ${tangle_test_sources})
target_link_libraries(tangle_tests PRIVATE tangle::tangle tangle_warnings doctest::doctest)
target_include_directories(tangle_tests PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
target_compile_definitions(tangle_tests PRIVATE
  TANGLE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  TANGLE_TEST_OUTPUT_DIR="${CMAKE_CURRENT_BINARY_DIR}/output")
doctest_discover_tests(tangle_tests)

# The element kernels run with Eigen's allocation guard on (EIGEN_RUNTIME_NO_MALLOC): a separate
# executable, since the macro changes Eigen's inline functions.
add_executable(tangle_no_malloc nomalloc/kernels_no_malloc.cpp)
target_link_libraries(tangle_no_malloc PRIVATE tangle::tangle tangle_warnings)
add_test(NAME "EnrichedBeam: kernels allocate nothing on the heap" COMMAND tangle_no_malloc)
