#include "reports/output_dir.hpp"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <set>
#include <stdexcept>

namespace fs = std::filesystem;

namespace reports {

OutputDir::OutputDir(const std::string& target) : target_(target) {
  std::error_code ec;
  if (fs::exists(target_, ec) && !fs::is_directory(target_, ec))
    throw std::runtime_error("cannot write the report into " + target_ + ": it is a file, not a folder");
  fs::create_directories(target_, ec);
  if (ec) throw std::runtime_error("cannot write the report into " + target_ + ": " + ec.message());
  // Staging and old folders of report runs that were killed (their process is gone) go.
  for (const auto& e : fs::directory_iterator(target_, ec)) {
    const std::string name = e.path().filename().string();
    for (const char* prefix : {".report-staging-", ".report-old-"}) {
      if (name.rfind(prefix, 0) != 0) continue;
      char* end = nullptr;
      const long pid = std::strtol(name.c_str() + std::strlen(prefix), &end, 10);
      std::error_code rm;
      if (end && *end == 0 && pid > 0 && kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) fs::remove_all(e.path(), rm);
    }
  }
  staging_ = (fs::path(target_) / (".report-staging-" + std::to_string(getpid()))).string();
  fs::remove_all(staging_, ec);
  if (!fs::create_directory(staging_, ec) || ec)
    throw std::runtime_error("cannot write the report into " + target_ + ": " + (ec ? ec.message() : "the staging folder exists"));
}

OutputDir::~OutputDir() {
  std::error_code ec;
  if (!committed_) fs::remove_all(staging_, ec);
}

std::string OutputDir::path(const std::string& relative) {
  const fs::path p = fs::path(staging_) / relative;
  std::error_code ec;
  fs::create_directories(p.parent_path(), ec);
  if (ec) throw std::runtime_error("cannot make the folder " + p.parent_path().string() + ": " + ec.message());
  return p.string();
}

void OutputDir::write(const std::string& relative, const std::string& content) {
  const std::string p = path(relative);
  std::FILE* f = std::fopen(p.c_str(), "wb");
  if (!f) throw std::runtime_error("cannot write " + relative + " of the report: " + std::strerror(errno));
  const bool ok = std::fwrite(content.data(), 1, content.size(), f) == content.size();
  const int err = errno;
  if (std::fclose(f) != 0 || !ok) throw std::runtime_error("cannot write " + relative + " of the report: " + std::strerror(ok ? errno : err));
  add(relative);
}

bool OutputDir::has(const std::string& relative) const { return std::find(files_.begin(), files_.end(), relative) != files_.end(); }

void OutputDir::add(const std::string& relative) {
  if (!has(relative)) files_.push_back(relative);
}

void OutputDir::commit(const std::vector<std::string>& owned) {
  // Top-level entries of the staging folder, index.html last so a reader never finds an
  // index whose files are not there yet.
  std::vector<std::string> entries;
  for (const auto& e : fs::directory_iterator(staging_)) entries.push_back(e.path().filename().string());
  std::sort(entries.begin(), entries.end(), [](const std::string& a, const std::string& b) {
    return (a == "index.html") != (b == "index.html") ? b == "index.html" : a < b;
  });
  const fs::path old = fs::path(target_) / (".report-old-" + std::to_string(getpid()));
  std::error_code ec;
  fs::remove_all(old, ec);
  fs::create_directory(old, ec);
  if (ec) throw std::runtime_error("cannot write the report into " + target_ + ": " + ec.message());
  std::vector<std::pair<fs::path, fs::path>> moves;  // made so far, undone in reverse on failure
  const auto move = [&](const fs::path& from, const fs::path& to) {
    fs::rename(from, to, ec);
    if (ec) throw std::runtime_error("cannot move " + from.string() + " to " + to.string() + ": " + ec.message());
    moves.emplace_back(from, to);
  };
  try {
    // What an earlier report wrote and this one does not goes with the rest of it.
    for (const std::string& e : owned)
      if (std::find(entries.begin(), entries.end(), e) == entries.end() && fs::exists(fs::path(target_) / e, ec))
        move(fs::path(target_) / e, old / e);
    for (const std::string& e : entries) {
      const fs::path to = fs::path(target_) / e;
      if (fs::exists(to, ec)) move(to, old / e);  // out of the way (a folder cannot be renamed over a full one)
      move(fs::path(staging_) / e, to);
    }
  } catch (const std::exception&) {
    for (auto it = moves.rbegin(); it != moves.rend(); ++it) fs::rename(it->second, it->first, ec);  // the earlier report back
    fs::remove_all(old, ec);
    throw;
  }
  committed_ = true;
  fs::remove_all(old, ec);
  fs::remove_all(staging_, ec);
}

}  // namespace reports
