// Small planar geometry shared by contact detection and the force pass.
#pragma once

#include <algorithm>
#include <cstdint>
#include <numeric>
#include <vector>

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

// Morton (Z-curve) key of a cell: interleaved bits of its column and row. Bodies stored in
// this order are neighbours in memory when they are neighbours in space.
inline std::uint64_t morton_key(std::uint32_t cx, std::uint32_t cy) {
  std::uint64_t m = 0;
  for (int bit = 0; bit < 32; ++bit)
    m |= (static_cast<std::uint64_t>((cx >> bit) & 1u) << (2 * bit)) | (static_cast<std::uint64_t>((cy >> bit) & 1u) << (2 * bit + 1));
  return m;
}

// The order of n points along the Morton curve over square cells of side `cell`, ties kept in
// index order; xy(k) gives point k as a pair (x, y), coordinates below 0 counting as 0.
template <class XY>
std::vector<std::size_t> morton_order(std::size_t n, double cell, XY xy) {
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::vector<std::uint64_t> key(n);
  for (std::size_t k = 0; k < n; ++k) {
    const auto [x, y] = xy(k);
    key[k] = morton_key(static_cast<std::uint32_t>(std::max(0.0, x) / cell), static_cast<std::uint32_t>(std::max(0.0, y) / cell));
  }
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return key[a] < key[b]; });
  return order;
}

}  // namespace dem
