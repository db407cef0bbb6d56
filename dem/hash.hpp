// A small, fixed 64-bit hash (FNV-1a) for state fingerprints: the same bytes give the same
// value on every machine and build.
#pragma once

#include <cstdint>
#include <span>

namespace dem {

inline std::uint64_t fnv1a64(std::span<const std::uint8_t> bytes, std::uint64_t h = 14695981039346656037ull) {
  for (std::uint8_t b : bytes) {
    h ^= b;
    h *= 1099511628211ull;
  }
  return h;
}

}  // namespace dem
