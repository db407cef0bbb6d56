// Command-line options that describe a bed, shared by `regolith bed` and `regolith wheel`,
// and their translation into dem::scenes::BedSpec (with the messages for bad values).
#pragma once

#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "dem/scenes/bed.hpp"

namespace runner {

struct BedOptions {
  double length = 0.3;  // m
  double depth = 0.05;  // m
  std::string gsd = "li2010-scaled";
  std::vector<std::string> shapes{"lobe1", "lobe2", "lobe3", "lobe4"};
  std::vector<std::string> templates;  // user-defined: "centre;angle/distance/radius;..."
  std::string shape_model = "clump";
  double rolling_friction = 0.0;
  double size_scale = 1.0;
  double grading_surface = 1.0, grading_bottom = 1.0;
  std::string mass_model = "disk";
  double density = 2770, kn = 5e7, ks = 5e7, friction = 0.18, damping = 0.7;
  double wall_friction = 0.18;
  double kinetic_ratio = 1e-4, unbalanced_ratio = 1e-2;
  double dt_safety = 0.2;  // dt = this x the critical step
  long long max_settle_steps = 0;  // 0 = twenty fall times through the depth
  unsigned long long seed = 1;
  std::string bed_csv;  // a bed of given disks instead (see add_bed_csv_option)
};

// Registers the options on cmd. with_geometry = false leaves out length (a scene that sizes
// the bed itself).
void add_bed_options(CLI::App* cmd, BedOptions& o, bool with_geometry = true);

// --bed-csv FILE: settle the disks of FILE (x,y,radius[,body] in m) as the bed instead of
// drawing and packing one; its bounding box sets the bin and its grains the GSD.
CLI::Option* add_bed_csv_option(CLI::App* cmd, BedOptions& o);

// Throws std::invalid_argument naming the option and what it allows.
dem::scenes::BedSpec bed_spec(const BedOptions& o, double gravity);

// "0.5:0,0.75:20,..." (mm : % passing) or a built-in name.
dem::scenes::Gsd parse_gsd(const std::string& text);
// "0.7;0/0.45/0.55;180/0.45/0.55" -> centre fraction and angular disks (deg / fraction / fraction).
dem::scenes::ShapeTemplate parse_template(const std::string& text, const std::string& name);

// The help paragraph that lists the built-in shapes with their figures.
std::string shapes_help();

}  // namespace runner
