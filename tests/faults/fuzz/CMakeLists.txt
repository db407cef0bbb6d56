# The libFuzzer targets (configured with REGOLITH_FUZZ=ON and clang; see tests/faults/campaign.sh).
foreach(target study query)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()
target_link_libraries(fuzz_study PRIVATE regolith_study)
target_link_libraries(fuzz_query PRIVATE regolith_db)
