add_executable(cantilever cantilever.cpp)
target_link_libraries(cantilever PRIVATE tangle::tangle tangle_warnings)

add_executable(custom_law custom_law.cpp)
target_link_libraries(custom_law PRIVATE tangle::tangle tangle_warnings)

add_executable(compress_sample compress_sample.cpp)
target_link_libraries(compress_sample PRIVATE tangle::tangle tangle_warnings)
target_compile_definitions(
    compress_sample PRIVATE TANGLE_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/scripts/plot_compression.py")
