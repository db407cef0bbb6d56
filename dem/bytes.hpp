// Little-endian host-layout byte streams for checkpoints: plain values, arrays and strings
// with their lengths. A reader that runs past the end or meets a bad flag throws
// std::runtime_error ("checkpoint is corrupt: ...").
#pragma once

#include <cstdint>
#include <cstring>
#include <span>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace dem {

class ByteWriter {
 public:
  template <class T>
  void pod(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
    out.insert(out.end(), p, p + sizeof(T));
  }
  template <class T>
  void vec(const std::vector<T>& v) {
    pod<std::uint64_t>(v.size());
    const auto* p = reinterpret_cast<const std::uint8_t*>(v.data());
    out.insert(out.end(), p, p + v.size() * sizeof(T));
  }
  void str(const std::string& s) {
    pod<std::uint64_t>(s.size());
    out.insert(out.end(), s.begin(), s.end());
  }
  std::vector<std::uint8_t> out;
};

class ByteReader {
 public:
  explicit ByteReader(std::span<const std::uint8_t> b) : bytes(b) {}
  template <class T>
  T pod() {
    T v;
    need(sizeof(T));
    std::memcpy(&v, bytes.data() + at, sizeof(T));
    at += sizeof(T);
    return v;
  }
  template <class T>
  void vec(std::vector<T>& v) {
    const auto n = pod<std::uint64_t>();
    if (n > bytes.size() / sizeof(T)) fail("array length " + std::to_string(n));
    need(n * sizeof(T));
    v.resize(n);
    if (n) std::memcpy(v.data(), bytes.data() + at, n * sizeof(T));
    at += n * sizeof(T);
  }
  // A bool stored as one byte; anything but 0 or 1 means a damaged file.
  bool flag() {
    const auto v = pod<std::uint8_t>();
    if (v > 1) fail("flag byte " + std::to_string(v));
    return v == 1;
  }
  std::string str() {
    const auto n = pod<std::uint64_t>();
    need(n);
    std::string s(reinterpret_cast<const char*>(bytes.data() + at), n);
    at += n;
    return s;
  }
  void need(std::size_t n) const {
    if (at + n > bytes.size()) fail("truncated at byte " + std::to_string(at));
  }
  [[noreturn]] static void fail(const std::string& why) { throw std::runtime_error("checkpoint is corrupt: " + why); }
  std::span<const std::uint8_t> bytes;
  std::size_t at = 0;
};

}  // namespace dem
