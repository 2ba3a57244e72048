add_executable(cantilever cantilever.cpp)
target_link_libraries(cantilever PRIVATE tangle::tangle tangle_warnings)
