find_package(doctest 2.4 REQUIRED)
include(doctest)

file(GLOB_RECURSE tangle_test_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.test.cpp")
add_executable(tangle_tests ${tangle_test_sources})
target_link_libraries(tangle_tests PRIVATE tangle::tangle tangle_warnings doctest::doctest)
target_include_directories(tangle_tests PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
target_compile_definitions(tangle_tests PRIVATE
  TANGLE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  TANGLE_TEST_OUTPUT_DIR="${CMAKE_CURRENT_BINARY_DIR}/output")
if(TANGLE_MUMPS_FOUND)
  target_link_libraries(tangle_tests PRIVATE tangle_mumps) # tests/solver/mumps.test.cpp
endif()
doctest_discover_tests(tangle_tests)
# doctest_discover_tests() keeps test names in CMake lists: a ';' in a name splits it into two
# ctest entries that select no test case and pass without running one; none may have one.
add_test(NAME "every test case runs under ctest: no semicolon in a test name"
         COMMAND "${CMAKE_COMMAND}" -DTESTS=$<TARGET_FILE:tangle_tests>
                 -P "${CMAKE_CURRENT_SOURCE_DIR}/check_test_names.cmake")

# Unity build of the suite, in groups of test files that instantiate the same templates (the
# beam elements, the model, Newton, the contact): each group compiles them once instead of once
# per file, which halves the suite's build. Each file keeps its names in its own namespace,
# TANGLE_TEST_UNIT, unique per file in a unity build. -DTANGLE_UNITY_TESTS=OFF builds one
# translation unit per file (faster to rebuild after editing one test).
option(TANGLE_UNITY_TESTS "Build the test suite as a few unity translation units" ON)
if(TANGLE_UNITY_TESTS)
  set_target_properties(tangle_tests PROPERTIES
    UNITY_BUILD ON UNITY_BUILD_MODE GROUP UNITY_BUILD_UNIQUE_ID TANGLE_TEST_UNIT)
  foreach(src IN LISTS tangle_test_sources)
    file(RELATIVE_PATH rel "${CMAKE_CURRENT_SOURCE_DIR}" "${src}")
    if(rel MATCHES "^(beam|bc|core|io)/" OR rel MATCHES "^solver/(newton|adaptive)")
      set(group mechanics)
    elseif(rel MATCHES "^contact/(fibre_contact|laws)" OR rel MATCHES "^assembly/")
      set(group contact_mechanics)
    elseif(rel MATCHES "^(contact|search)/")
      set(group detection)
    elseif(rel MATCHES "^(experiment|sample)/" OR rel MATCHES "^solver/")
      set(group experiment)
    else()
      set(group other)
    endif()
    set_source_files_properties("${src}" PROPERTIES UNITY_GROUP "${group}")
  endforeach()
else()
  target_compile_definitions(tangle_tests PRIVATE TANGLE_TEST_UNIT=tangle_test_unit)
endif()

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
  # One program of two translation units, one built with -mavx2 -mfma: each keeps its own
  # CellSweep variant (an ISA-named inline namespace) and finds BruteForce's pairs.
  add_executable(tangle_cell_sweep_isa simd/cell_sweep_isa_main.cpp simd/cell_sweep_isa_avx2.cpp)
  target_link_libraries(tangle_cell_sweep_isa PRIVATE tangle::tangle tangle_warnings)
  target_include_directories(tangle_cell_sweep_isa PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
  set_source_files_properties(simd/cell_sweep_isa_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
  add_test(NAME "CellSweep: AVX2 and default translation units of one program keep their own variants"
           COMMAND tangle_cell_sweep_isa)
  set_tests_properties(
    "CellSweep: AVX2 and default translation units of one program keep their own variants"
    PROPERTIES SKIP_RETURN_CODE 77)
endif()

# Every public header compiles on its own: one generated translation unit per header that only
# includes it, built as an object library with stricter warnings (as errors). Eigen's headers
# come from an imported target, hence as system headers whose warnings do not count. scripts/test
# runs clang-tidy on these translation units.
option(TANGLE_HEADER_CHECK "Compile every public header on its own, with strict warnings" ON)
if(TANGLE_HEADER_CHECK)
  file(GLOB_RECURSE tangle_public_headers CONFIGURE_DEPENDS RELATIVE "${PROJECT_SOURCE_DIR}/include"
       "${PROJECT_SOURCE_DIR}/include/tangle/*.hpp")
  set(tangle_header_units)
  if(NOT TANGLE_MUMPS_FOUND)
    list(REMOVE_ITEM tangle_public_headers "tangle/solver/mumps.hpp")
  endif()
  foreach(header IN LISTS tangle_public_headers)
    string(REGEX REPLACE "\\.hpp$" ".cpp" unit "${header}")
    set(unit "${CMAKE_CURRENT_BINARY_DIR}/header_check/${unit}")
    file(CONFIGURE OUTPUT "${unit}" CONTENT "#include <${header}>\n" @ONLY)
    list(APPEND tangle_header_units "${unit}")
  endforeach()
  add_library(tangle_header_check OBJECT ${tangle_header_units})
  target_link_libraries(tangle_header_check PRIVATE tangle::tangle)
  if(TANGLE_MUMPS_FOUND)
    target_link_libraries(tangle_header_check PRIVATE tangle_mumps)
  endif()
  target_compile_options(tangle_header_check PRIVATE
    $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Werror>)
endif()

# Terms whose roles are inconsistent do not compile: each file in compile_fail/ instantiates a
# model on such a term, and its test passes when the compiler refuses it with the roles' message.
foreach(case IN ITEMS wrong_history_signature undeclared_history)
  set(name "Roles: a model on a term with ${case} does not compile")
  string(REPLACE "_" " " name "${name}")
  add_test(NAME "${name}"
           COMMAND "${CMAKE_CXX_COMPILER}" -std=c++20 -fsyntax-only
                   "-I${PROJECT_SOURCE_DIR}/include"
                   "-I$<JOIN:$<TARGET_PROPERTY:Eigen3::Eigen,INTERFACE_INCLUDE_DIRECTORIES>,;-I>"
                   "${CMAKE_CURRENT_SOURCE_DIR}/compile_fail/${case}.cpp"
           COMMAND_EXPAND_LISTS)
  set_tests_properties("${name}" PROPERTIES PASS_REGULAR_EXPRESSION "declares Role::history")
endforeach()
