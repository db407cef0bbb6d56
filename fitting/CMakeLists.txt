# regolith_fitting: traction-curve models and their Ceres fits, classical terramechanics,
# surrogate tables. Knows neither SQLite nor the engine.
add_library(regolith_fitting STATIC
  terramech.cpp
  fit.cpp
  surrogate.cpp
  mohr_coulomb.cpp
)
target_include_directories(regolith_fitting PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(regolith_fitting PUBLIC Eigen3::Eigen Ceres::ceres)
