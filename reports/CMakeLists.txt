# regolith_reports: CSV, gnuplot plots (gnuplot runs at report time), cairo pictures, VTK
# PolyData snapshots and the index page. Knows neither the engine nor the store.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
add_library(regolith_reports STATIC
  csv.cpp
  gnuplot.cpp
  picture.cpp
  vtp.cpp
  html.cpp
  output_dir.cpp
)
target_include_directories(regolith_reports PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(regolith_reports PUBLIC PkgConfig::CAIRO)
