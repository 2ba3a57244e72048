add_executable(cantilever cantilever.cpp)
target_link_libraries(cantilever PRIVATE tangle::tangle tangle_warnings)

add_executable(custom_law custom_law.cpp)
target_link_libraries(custom_law PRIVATE tangle::tangle tangle_warnings)

add_executable(compress_sample compress_sample.cpp)
target_link_libraries(compress_sample PRIVATE tangle::tangle tangle_warnings)
target_compile_definitions(
    compress_sample PRIVATE TANGLE_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/scripts/plot_compression.py")

# The application's command line: bad input refused before any work, naming the value; a run
# never replaces an earlier one unasked.
if(TANGLE_BUILD_TESTS)
  set(cli "${CMAKE_CURRENT_BINARY_DIR}/cli")
  set(quick --box 0.5 --compression 0.005 --no-plots --quiet)
  add_test(NAME "compress_sample: a seed of 3e9 runs (seeds are 64-bit)"
           COMMAND compress_sample --seed 3000000000 ${quick} --out "${cli}/seed" --force)
  set_tests_properties("compress_sample: a seed of 3e9 runs (seeds are 64-bit)"
                       PROPERTIES FIXTURES_SETUP cli_run)
  add_test(NAME "compress_sample: a folder holding a run is refused without --force"
           COMMAND compress_sample --seed 3000000000 ${quick} --out "${cli}/seed")
  set_tests_properties("compress_sample: a folder holding a run is refused without --force"
                       PROPERTIES FIXTURES_REQUIRED cli_run)
  add_test(NAME "compress_sample: --resume refuses options that contradict the run's settings"
           COMMAND compress_sample --resume "${cli}/seed" --friction 0.3 --no-plots)
  add_test(NAME "compress_sample: an empty --out is refused"
           COMMAND compress_sample --out "" ${quick})
  add_test(NAME "compress_sample: a negative seed is refused"
           COMMAND compress_sample --seed -1 ${quick} --out "${cli}/negative")
  add_test(NAME "compress_sample: steps are checked as given"
           COMMAND compress_sample --min-step 0.1 --max-step 0.01 ${quick} --out "${cli}/steps")
  set_tests_properties(
    "compress_sample: a folder holding a run is refused without --force"
    PROPERTIES PASS_REGULAR_EXPRESSION "holds an earlier run \\(settings.txt\\)")
  set_tests_properties(
    "compress_sample: --resume refuses options that contradict the run's settings" PROPERTIES
    FIXTURES_REQUIRED cli_run
    PASS_REGULAR_EXPRESSION "option --friction 0.3 with --resume: the run in .* has 0.2")
  set_tests_properties("compress_sample: an empty --out is refused" PROPERTIES
    PASS_REGULAR_EXPRESSION "--out: an empty folder name")
  set_tests_properties("compress_sample: a negative seed is refused" PROPERTIES
    PASS_REGULAR_EXPRESSION "'-1': expected an integer from 0 to 18446744073709551615")
  set_tests_properties("compress_sample: steps are checked as given" PROPERTIES
    PASS_REGULAR_EXPRESSION "largest step = 0.01: expected at least the smallest step, 0.1")
  add_test(NAME "compress_sample: --help-all lists every option in its group"
           COMMAND compress_sample --help-all)
  set_tests_properties("compress_sample: --help-all lists every option in its group" PROPERTIES
    PASS_REGULAR_EXPRESSION "numerics \\(--help-all\\):.*--penalty V.*--verbose-solver V")
  add_test(NAME "compress_sample: --help leaves the numerical options to --help-all"
           COMMAND compress_sample --help)
  set_tests_properties("compress_sample: --help leaves the numerical options to --help-all"
    PROPERTIES PASS_REGULAR_EXPRESSION "loading:.*--compression V"
    FAIL_REGULAR_EXPRESSION "--penalty V")
  add_test(NAME "compress_sample: SIGTERM stops at a checkpoint, --resume finishes the run"
           COMMAND sh "${PROJECT_SOURCE_DIR}/tests/cli/interrupt.sh"
                   $<TARGET_FILE:compress_sample> "${cli}/interrupt")
endif()
