// Sums that need a fixed order, taken in eight lanes: the chunk's item q goes to lane q % 8,
// each lane adds its items in order, and the chunk's sum is the lanes' added in a fixed tree.
// So every instruction set and thread count gives the same bits, and the eight running sums
// fit one vector, where a single one waited on its own last result at every item.
#pragma once

#include <cstddef>

namespace dem {

inline constexpr std::size_t kLanes = 8;

inline double lane_tree(const double (&v)[kLanes]) {
  return ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7]));
}

}  // namespace dem
