// Small planar geometry shared by contact detection and the force pass.
#pragma once

#include <algorithm>

namespace dem {

struct Point {
  double x, y;  // m
};

// The point of segment ab closest to p (a itself when the segment has no length).
inline Point closest_on_segment(double px, double py, double ax, double ay, double bx, double by) {
  const double ux = bx - ax, uy = by - ay;
  const double len2 = ux * ux + uy * uy;
  const double t = len2 > 0 ? std::clamp(((px - ax) * ux + (py - ay) * uy) / len2, 0.0, 1.0) : 0.0;
  return {ax + t * ux, ay + t * uy};
}

}  // namespace dem
