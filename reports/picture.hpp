// Particle pictures through cairo, as PNG and SVG: grains coloured by a value on a colour
// scale with its unit, solid bodies in grey, force lines whose width grows with the force,
// and paths (grain trajectories). World coordinates are metres, y up.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace reports {

struct Disk {
  double x, y, r;
  double value;  // on the colour scale; NaN: drawn in neutral grey
};

struct ForceLine {
  double x1, y1, x2, y2;
  double force;  // magnitude; width grows linearly with it up to the largest
};

struct Path {
  std::vector<std::array<double, 2>> points;
  double value;  // colour
};

struct Picture {
  std::string title;
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;  // the window shown, m
  std::vector<Disk> disks;
  std::string value_label;  // the colour scale's name and unit, "speed, m/s"
  double vmin = 0, vmax = 1;
  std::vector<Disk> solids;                             // wheel disks (grey, dark edge)
  std::vector<std::vector<std::array<double, 2>>> outlines;  // closed polygons: rim, lugs
  std::vector<ForceLine> forces;
  std::string force_label;  // "contact force, N/m"
  std::vector<Path> paths;
  std::string note;         // a line under the picture (what is drawn, where it comes from)
};

// The colour of t in [0, 1] on a perceptually even blue-green-yellow scale.
std::array<double, 3> colour_of(double t);

// Writes the picture width pixels wide (height from the window's aspect, plus the title and
// the colour scale) as png_path, and as svg_path at the same nominal size. Throws
// std::runtime_error naming the file when cairo cannot write it.
void render(const Picture& p, int width, const std::string& png_path, const std::string& svg_path);

}  // namespace reports
