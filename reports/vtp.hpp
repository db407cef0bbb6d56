// Snapshots as VTK XML PolyData (.vtp) for ParaView: grain centres as vertices with radius,
// velocity and body id; the contact-force network as lines with the force.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace reports {

struct VtpPoints {
  std::vector<float> x, y, r, vx, vy;
  std::vector<int> body;  // empty: not written
};

struct VtpLines {
  std::vector<std::array<float, 4>> ends;   // x1, y1, x2, y2
  std::vector<std::array<float, 2>> force;  // fx, fy
};

// The file's text (ASCII data arrays, z = 0). Use ParaView's "Point Gaussian" representation
// with the radius array as scale for disks.
std::string vtp_points(const VtpPoints& p);
std::string vtp_lines(const VtpLines& l);

}  // namespace reports
