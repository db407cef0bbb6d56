# Google Benchmark binary for the engine (regolith bench is the user-facing equivalent).
add_executable(regolith_bench engine_bench.cpp)
target_link_libraries(regolith_bench PRIVATE regolith_runner benchmark::benchmark)
