#include "reports/vtp.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace reports {
namespace {

std::string head(std::size_t points, std::size_t verts, std::size_t lines) {
  return "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\">\n<PolyData>\n"
         "<Piece NumberOfPoints=\"" + std::to_string(points) + "\" NumberOfVerts=\"" + std::to_string(verts) + "\" NumberOfLines=\"" +
         std::to_string(lines) + "\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n";
}

const char* kTail = "</Piece>\n</PolyData>\n</VTKFile>\n";

template <class F>
std::string array(const char* type, const char* name, int components, std::size_t n, F value) {
  std::string s = std::string("<DataArray type=\"") + type + "\"" + (name[0] ? std::string(" Name=\"") + name + "\"" : "") +
                  " NumberOfComponents=\"" + std::to_string(components) + "\" format=\"ascii\">\n";
  char b[32];
  for (std::size_t i = 0; i < n; ++i) {
    for (int c = 0; c < components; ++c) {
      const double v = value(i, c);
      if (type[0] == 'I') std::snprintf(b, sizeof b, "%lld", static_cast<long long>(v));
      else std::snprintf(b, sizeof b, "%.7g", std::isfinite(v) ? v : 0.0);
      s += b;
      s += ' ';
    }
    if (i % 8 == 7) s += '\n';
  }
  return s + "\n</DataArray>\n";
}

}  // namespace

std::string vtp_points(const VtpPoints& p) {
  const std::size_t n = p.x.size();
  if (p.y.size() != n || p.r.size() != n || p.vx.size() != n || p.vy.size() != n || (!p.body.empty() && p.body.size() != n))
    throw std::invalid_argument("vtp_points: the arrays differ in length");
  std::string s = head(n, n, 0);
  s += "<PointData Scalars=\"radius\" Vectors=\"velocity\">\n";
  s += array("Float32", "radius", 1, n, [&](std::size_t i, int) { return p.r[i]; });
  s += array("Float32", "velocity", 3, n, [&](std::size_t i, int c) { return c == 0 ? p.vx[i] : c == 1 ? p.vy[i] : 0.0f; });
  if (!p.body.empty()) s += array("Int32", "body", 1, n, [&](std::size_t i, int) { return p.body[i]; });
  s += "</PointData>\n<Points>\n";
  s += array("Float32", "", 3, n, [&](std::size_t i, int c) { return c == 0 ? p.x[i] : c == 1 ? p.y[i] : 0.0f; });
  s += "</Points>\n<Verts>\n";
  s += array("Int32", "connectivity", 1, n, [](std::size_t i, int) { return static_cast<double>(i); });
  s += array("Int32", "offsets", 1, n, [](std::size_t i, int) { return static_cast<double>(i + 1); });
  return s + "</Verts>\n" + kTail;
}

std::string vtp_lines(const VtpLines& l) {
  const std::size_t n = l.ends.size();
  if (l.force.size() != n) throw std::invalid_argument("vtp_lines: ends and forces differ in length");
  std::string s = head(2 * n, 0, n);
  s += "<CellData Scalars=\"force_magnitude\" Vectors=\"force\">\n";
  s += array("Float32", "force_magnitude", 1, n, [&](std::size_t i, int) { return std::hypot(l.force[i][0], l.force[i][1]); });
  s += array("Float32", "force", 3, n, [&](std::size_t i, int c) { return c < 2 ? l.force[i][static_cast<std::size_t>(c)] : 0.0f; });
  s += "</CellData>\n<Points>\n";
  s += array("Float32", "", 3, 2 * n, [&](std::size_t i, int c) {
    const auto& e = l.ends[i / 2];
    return c == 2 ? 0.0f : e[(i % 2) * 2 + static_cast<std::size_t>(c)];
  });
  s += "</Points>\n<Lines>\n";
  s += array("Int32", "connectivity", 1, 2 * n, [](std::size_t i, int) { return static_cast<double>(i); });
  s += array("Int32", "offsets", 1, n, [](std::size_t i, int) { return static_cast<double>(2 * (i + 1)); });
  return s + "</Lines>\n" + kTail;
}

}  // namespace reports
