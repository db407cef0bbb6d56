// Files a command writes: whole or not at all (written beside the target, then renamed).
#pragma once

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include <unistd.h>

namespace runner {

inline void write_file_atomic(const std::filesystem::path& path, std::span<const char> bytes) {
  // A name of its own per process and call: jobs writing the same file at once each rename
  // a complete copy into place, and the last one wins.
  static std::atomic<unsigned> serial{0};
  const std::filesystem::path tmp =
      path.string() + ".partial." + std::to_string(::getpid()) + "." + std::to_string(serial.fetch_add(1));
  std::ofstream f(tmp, std::ios::binary);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  f.close();  // a full disk may show only when the last bytes are flushed
  if (!f) {
    const int why = errno;
    std::error_code ec;
    std::filesystem::remove(tmp, ec);  // nothing half-written is left beside the file
    throw std::runtime_error("cannot write " + path.string() + (why ? std::string(": ") + std::strerror(why) : std::string()));
  }
  std::filesystem::rename(tmp, path);
}

inline void write_file_atomic(const std::filesystem::path& path, const std::string& text) {
  write_file_atomic(path, std::span<const char>(text.data(), text.size()));
}

inline void write_file_atomic(const std::filesystem::path& path, const std::vector<std::uint8_t>& bytes) {
  write_file_atomic(path, std::span<const char>(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

inline std::vector<std::uint8_t> read_file(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  if (!f) throw std::runtime_error("cannot read " + p.string());
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

}  // namespace runner
