# Fails when the name of a doctest test case holds a semicolon: doctest_discover_tests() keeps
# the names in CMake lists, and such a name becomes two ctest entries that select no test case
# and pass without running one (tests/CMakeLists.txt).
#
#   cmake -DTESTS=path/to/tangle_tests -P check_test_names.cmake
execute_process(COMMAND "${TESTS}" --list-test-cases --no-version
                OUTPUT_VARIABLE listed RESULT_VARIABLE status)
if(NOT status EQUAL 0)
  message(FATAL_ERROR "${TESTS} --list-test-cases: exit status ${status}")
endif()
string(ASCII 59 semicolon)
string(REPLACE "${semicolon}" "<semicolon>" listed "${listed}")
string(REPLACE "\n" ";" lines "${listed}")
set(bad "")
foreach(line IN LISTS lines)
  if(line MATCHES "<semicolon>")
    string(APPEND bad "\n  ${line}")
  endif()
endforeach()
if(NOT bad STREQUAL "")
  message(FATAL_ERROR "test case names with a semicolon (ctest would not run them):${bad}")
endif()
