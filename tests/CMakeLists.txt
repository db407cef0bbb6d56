# GoogleTest suites mirroring the source folders.
include(GoogleTest)

# Under REGOLITH_SANITIZE the tests (and the regolith processes they start) read the
# LeakSanitizer suppressions of third-party caches.
set(regolith_test_env "")
if(REGOLITH_SANITIZE)
  set(regolith_test_env "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp")
endif()

function(regolith_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE regolith_runner GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900 ENVIRONMENT "${regolith_test_env}")
endfunction()

regolith_test(dem_tests
  dem/mass_properties_test.cpp
  dem/contact_law_test.cpp
  dem/neighbor_search_test.cpp
  dem/world_test.cpp
  dem/placement_test.cpp
  dem/bond_test.cpp
  dem/biaxial_test.cpp
  dem/validation_test.cpp
  dem/bed_test.cpp
  dem/wheel_test.cpp
)

# Checkpoints of earlier formats that this build must still read.
target_compile_definitions(dem_tests PRIVATE REGOLITH_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/dem/data")

# The step's allocations, counted by a replaced operator new: a binary of its own, and not
# under the sanitizers, which replace operator new themselves.
if(NOT REGOLITH_SANITIZE)
  regolith_test(step_alloc_tests dem/allocation_test.cpp)
endif()

regolith_test(fitting_tests
  fitting/fit_test.cpp
  fitting/mohr_coulomb_test.cpp
)

regolith_test(reports_tests
  reports/reports_test.cpp
)
target_include_directories(reports_tests PRIVATE ${PROJECT_SOURCE_DIR})

regolith_test(runner_tests
  runner/cli_test.cpp
  runner/study_test.cpp
  runner/store_test.cpp
  runner/report_test.cpp
  runner/converge_test.cpp
  runner/stability_test.cpp
  runner/cluster_test.cpp
)
target_compile_definitions(runner_tests PRIVATE REGOLITH_BIN="$<TARGET_FILE:regolith>" REGOLITH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(runner_tests regolith)

# A single-node SLURM started inside the test (Debian slurm-wlm and munge): export, submit,
# cancel and resubmit a task, merge, and compare with a local run bit for bit.
add_test(NAME slurm COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/slurm_test.sh $<TARGET_FILE:regolith> ${PROJECT_SOURCE_DIR})
set_tests_properties(slurm PROPERTIES LABELS slurm TIMEOUT 900 ENVIRONMENT "${regolith_test_env}")

# Fuzz inputs kept under tests/faults/corpus (seeds, and every input a fuzzer crashed on),
# replayed through the fuzz targets without libFuzzer; the study files under studies/ too.
foreach(target study query)
  add_executable(fuzz_${target}_replay faults/fuzz/fuzz_${target}.cpp faults/fuzz/replay_main.cpp)
endforeach()
target_link_libraries(fuzz_study_replay PRIVATE regolith_study)
target_link_libraries(fuzz_query_replay PRIVATE regolith_db)
add_test(NAME fuzz_study_replay COMMAND fuzz_study_replay ${CMAKE_CURRENT_SOURCE_DIR}/faults/corpus/study ${PROJECT_SOURCE_DIR}/studies)
add_test(NAME fuzz_query_replay COMMAND fuzz_query_replay ${CMAKE_CURRENT_SOURCE_DIR}/faults/corpus/query)
set_tests_properties(fuzz_study_replay fuzz_query_replay PROPERTIES LABELS faults TIMEOUT 300 ENVIRONMENT "${regolith_test_env}")

# The fault campaign's CI version (tests/faults/campaign.sh --quick; without --quick it is the
# full campaign of the README's reliability section): kill -9 at random moments and on store
# writes, a stalled runner, full disks, locks and read-only files, hostile input, older and
# newer stores; then the two fuzz targets for a few seconds each (built by scripts/test, or by
# the campaign when missing).
add_test(NAME faults COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/faults/campaign.sh --quick --regolith $<TARGET_FILE:regolith>
  kill stall full locked hostile skew)
add_test(NAME fuzz COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/faults/campaign.sh --quick --regolith $<TARGET_FILE:regolith>
  --fuzzers ${PROJECT_SOURCE_DIR}/build-fuzz fuzz)
set_tests_properties(faults fuzz PROPERTIES LABELS faults TIMEOUT 900 ENVIRONMENT "${regolith_test_env}")
