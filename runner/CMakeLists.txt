# regolith_study: study files, their validation and job identities (also what the fuzzers drive).
add_library(regolith_study STATIC
  study.cpp
  flat_json.cpp
  wheel_job.cpp
  fidelity.cpp
  scene_options.cpp
  bed_csv.cpp
)
target_include_directories(regolith_study PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(regolith_study PRIVATE ${XXHASH_INCLUDE_DIR})
target_link_libraries(regolith_study PUBLIC regolith_dem CLI11::CLI11 PRIVATE tomlplusplus::tomlplusplus ${XXHASH_LIBRARY})

# regolith_runner: executor on TBB and the command line; `regolith` the executable.
add_library(regolith_runner STATIC
  cli.cpp
  tbb_executor.cpp
  cli_validate.cpp
  cli_bench.cpp
  cli_bed.cpp
  cli_wheel.cpp
  cli_biaxial.cpp
  cli_calibrate.cpp
  calibrate.cpp
  biaxial_job.cpp
  cli_store.cpp
  cli_run.cpp
  cli_fit.cpp
  analysis.cpp
  cli_report.cpp
  cli_converge.cpp
  converge.cpp
  cluster.cpp
  cli_cluster.cpp
)
target_include_directories(regolith_runner PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(regolith_runner PRIVATE ${XXHASH_INCLUDE_DIR})
target_link_libraries(regolith_runner PUBLIC regolith_study regolith_dem regolith_db regolith_fitting regolith_reports TBB::tbb CLI11::CLI11 Threads::Threads
  PRIVATE tomlplusplus::tomlplusplus ${XXHASH_LIBRARY})

add_executable(regolith main.cpp)
target_link_libraries(regolith PRIVATE regolith_runner)
