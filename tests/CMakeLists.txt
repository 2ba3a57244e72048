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

# The CellSweep block test on the instruction sets the main suite does not compile: the scalar
# fallback everywhere, AVX2 where the compiler can target it (skipped on a processor without it).
add_executable(tangle_cell_sweep_scalar simd/cell_sweep_paths.cpp)
target_link_libraries(tangle_cell_sweep_scalar PRIVATE tangle::tangle tangle_warnings)
target_include_directories(tangle_cell_sweep_scalar PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
target_compile_definitions(tangle_cell_sweep_scalar PRIVATE TANGLE_NO_SIMD)
add_test(NAME "CellSweep: scalar block test gives BruteForce's pairs"
         COMMAND tangle_cell_sweep_scalar)
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag("-mavx2" TANGLE_HAVE_MAVX2)
if(TANGLE_HAVE_MAVX2)
  add_executable(tangle_cell_sweep_avx2 simd/cell_sweep_paths.cpp)
  target_link_libraries(tangle_cell_sweep_avx2 PRIVATE tangle::tangle tangle_warnings)
  target_include_directories(tangle_cell_sweep_avx2 PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
  target_compile_options(tangle_cell_sweep_avx2 PRIVATE -mavx2)
  add_test(NAME "CellSweep: AVX2 block test gives BruteForce's pairs"
           COMMAND tangle_cell_sweep_avx2)
  set_tests_properties("CellSweep: AVX2 block test gives BruteForce's pairs"
                       PROPERTIES SKIP_RETURN_CODE 77)
endif()
