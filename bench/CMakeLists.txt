find_package(benchmark REQUIRED)

add_executable(bench_beam_element beam/element.bench.cpp)
target_link_libraries(bench_beam_element PRIVATE tangle::tangle tangle_warnings benchmark::benchmark)

add_executable(bench_assembly_solve solver/assembly_solve.bench.cpp)
target_link_libraries(bench_assembly_solve PRIVATE tangle::tangle tangle_warnings benchmark::benchmark)
target_include_directories(bench_assembly_solve PRIVATE "${PROJECT_SOURCE_DIR}/tests")

# The broad-phase benchmark compares with CGAL's box_intersection_d when CGAL is installed
# (Debian's libcgal-dev, header-only); CGAL is never a dependency of the library.
find_package(CGAL QUIET)
add_executable(bench_broad_phase search/broad_phase.bench.cpp)
target_link_libraries(bench_broad_phase PRIVATE tangle::tangle tangle_warnings benchmark::benchmark)
target_include_directories(bench_broad_phase PRIVATE "${PROJECT_SOURCE_DIR}/tests")
if(CGAL_FOUND)
  target_link_libraries(bench_broad_phase PRIVATE CGAL::CGAL)
  target_compile_definitions(bench_broad_phase PRIVATE TANGLE_HAVE_CGAL)
else()
  message(STATUS "CGAL not found: bench_broad_phase runs without the CGAL comparison")
endif()

add_executable(bench_detection contact/detection.bench.cpp)
target_link_libraries(bench_detection PRIVATE tangle::tangle tangle_warnings benchmark::benchmark)

add_executable(bench_contact_solve contact/contact_solve.bench.cpp)
target_link_libraries(bench_contact_solve PRIVATE tangle::tangle tangle_warnings benchmark::benchmark)
target_include_directories(bench_contact_solve PRIVATE "${PROJECT_SOURCE_DIR}/tests")

add_executable(bench_linear_solve solver/linear_solve.bench.cpp)
target_link_libraries(bench_linear_solve PRIVATE tangle::tangle tangle_warnings benchmark::benchmark)
if(TANGLE_MUMPS_FOUND)
  target_link_libraries(bench_linear_solve PRIVATE tangle_mumps)
endif()

# The compile-time probes of bench/compile_time.sh, built here so that they keep compiling.
add_executable(probe_beam_solver compile/beam_solver.cpp)
target_link_libraries(probe_beam_solver PRIVATE tangle::tangle tangle_warnings)
add_executable(probe_contact_stack compile/contact_stack.cpp)
target_link_libraries(probe_contact_stack PRIVATE tangle::tangle tangle_warnings)

# Tangents of a real run (record_tangents) and the solvers on them (bench_stored_tangents).
add_executable(record_tangents solver/record_tangents.cpp)
target_link_libraries(record_tangents PRIVATE tangle::tangle tangle_warnings)
add_executable(bench_stored_tangents solver/stored_tangents.bench.cpp)
target_link_libraries(bench_stored_tangents PRIVATE tangle::tangle tangle_warnings benchmark::benchmark)
if(TANGLE_MUMPS_FOUND)
  target_link_libraries(bench_stored_tangents PRIVATE tangle_mumps)
endif()
