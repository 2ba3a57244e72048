find_package(benchmark REQUIRED)

add_executable(bench_beam_element beam/element.bench.cpp)
target_link_libraries(bench_beam_element PRIVATE tangle::tangle tangle_warnings benchmark::benchmark)

add_executable(bench_assembly_solve solver/assembly_solve.bench.cpp)
target_link_libraries(bench_assembly_solve PRIVATE tangle::tangle tangle_warnings benchmark::benchmark)
target_include_directories(bench_assembly_solve PRIVATE "${PROJECT_SOURCE_DIR}/tests")
