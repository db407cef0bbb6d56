# regolith_dem: the engine. Eigen and the standard library only.
add_library(regolith_dem STATIC
  material.cpp
  electrostatics.cpp
  mass_properties.cpp
  world.cpp
  body_passes.cpp
  contact_detection.cpp
  contact_forces.cpp
  checkpoint.cpp
  scenes/validation.cpp
  scenes/packing.cpp
  scenes/settle.cpp
  scenes/grains.cpp
  scenes/bed.cpp
  scenes/charging.cpp
  scenes/steady_stats.cpp
  scenes/wheel.cpp
  scenes/biaxial.cpp
)
target_include_directories(regolith_dem PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(regolith_dem PUBLIC Eigen3::Eigen)
