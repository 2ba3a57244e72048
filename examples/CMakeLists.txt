add_executable(cantilever cantilever.cpp)
target_link_libraries(cantilever PRIVATE tangle::tangle tangle_warnings)

add_executable(custom_law custom_law.cpp)
target_link_libraries(custom_law PRIVATE tangle::tangle tangle_warnings)
