#include "reports/output_dir.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <random>
#include <set>
#include <stdexcept>

namespace fs = std::filesystem;

namespace reports {

namespace {

constexpr const char* kStaging = ".report-staging-";
constexpr const char* kOld = ".report-old-";
constexpr const char* kManifest = ".regolith-report-files";  // the top-level entries the last report wrote
constexpr const char* kLock = ".lock";

// A folder of this run, held with an exclusive lock on its .lock file while the run lives: a
// folder whose lock can be taken belongs to a run that is gone (on any host sharing the disk).
int hold(const fs::path& folder) {
  const int fd = open((folder / kLock).c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd >= 0 && flock(fd, LOCK_EX | LOCK_NB) != 0) {
    close(fd);
    return -1;
  }
  return fd;
}

std::string unique_tag() {
  char host[256] = "host";
  gethostname(host, sizeof host - 1);
  std::random_device rd;
  char b[64];
  std::snprintf(b, sizeof b, "-%d-%08x", static_cast<int>(getpid()), rd());
  return std::string(host) + b;
}

std::vector<std::string> read_manifest(const fs::path& f) {
  std::vector<std::string> names;
  std::FILE* in = std::fopen(f.c_str(), "r");
  if (!in) return names;
  char line[4096];
  while (std::fgets(line, sizeof line, in)) {
    std::string n(line);
    while (!n.empty() && (n.back() == '\n' || n.back() == '\r')) n.pop_back();
    if (!n.empty() && n.find('/') == std::string::npos && n != "." && n != "..") names.push_back(n);
  }
  std::fclose(in);
  return names;
}

}  // namespace

OutputDir::OutputDir(const std::string& target) : target_(target) {
  std::error_code ec;
  if (fs::exists(target_, ec) && !fs::is_directory(target_, ec))
    throw std::runtime_error("cannot write the report into " + target_ + ": it is a file, not a folder");
  fs::create_directories(target_, ec);
  if (ec) throw std::runtime_error("cannot write the report into " + target_ + ": " + ec.message());
  // Folders of report runs that are gone (their lock is free): a staging folder is dropped; an
  // old one (a run killed while committing) first gives back what the target lacks.
  for (const auto& e : fs::directory_iterator(target_, ec)) {
    const std::string name = e.path().filename().string();
    const bool staging = name.rfind(kStaging, 0) == 0, old = name.rfind(kOld, 0) == 0;
    if (!staging && !old) continue;
    if (!fs::exists(e.path() / kLock)) continue;  // not ours to judge
    const int fd = hold(e.path());
    if (fd < 0) continue;  // a live run
    std::error_code rm;
    if (old)
      for (const auto& x : fs::directory_iterator(e.path(), rm))
        if (x.path().filename() != kLock && !fs::exists(fs::path(target_) / x.path().filename())) fs::rename(x.path(), fs::path(target_) / x.path().filename(), rm);
    fs::remove_all(e.path(), rm);
    close(fd);
  }
  tag_ = unique_tag();
  staging_ = (fs::path(target_) / (kStaging + tag_)).string();
  if (!fs::create_directory(staging_, ec) || ec)
    throw std::runtime_error("cannot write the report into " + target_ + ": " + (ec ? ec.message() : "the staging folder exists"));
  lock_ = hold(staging_);
  if (lock_ < 0) throw std::runtime_error("cannot write the report into " + target_ + ": cannot lock its staging folder");
}

OutputDir::~OutputDir() {
  std::error_code ec;
  if (!committed_) fs::remove_all(staging_, ec);
  if (lock_ >= 0) close(lock_);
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

void OutputDir::commit() {
  // The new report's top-level entries, and the list of them for the next report.
  std::vector<std::string> entries;
  for (const auto& e : fs::directory_iterator(staging_)) {
    const std::string n = e.path().filename().string();
    if (n != kLock) entries.push_back(n);
  }
  {
    std::string list;
    for (const std::string& n : entries) list += n + "\n";
    write(kManifest, list);
    entries.push_back(kManifest);
  }
  // index.html last, so a reader never finds an index whose files are not there yet.
  std::sort(entries.begin(), entries.end(), [](const std::string& a, const std::string& b) {
    return (a == "index.html") != (b == "index.html") ? b == "index.html" : a < b;
  });
  const fs::path old = fs::path(target_) / (kOld + tag_);
  std::error_code ec;
  if (!fs::create_directory(old, ec) || ec) throw std::runtime_error("cannot write the report into " + target_ + ": " + ec.message());
  const int old_lock = hold(old);
  std::vector<std::pair<fs::path, fs::path>> moves;  // made so far, undone in reverse on failure
  const auto move = [&](const fs::path& from, const fs::path& to) {
    fs::rename(from, to, ec);
    if (ec) throw std::runtime_error("cannot move " + from.string() + " to " + to.string() + ": " + ec.message());
    moves.emplace_back(from, to);
  };
  try {
    // What the earlier report wrote (its list says) and this one does not goes with the rest
    // of it; anything else in the folder is not the report's and stays.
    for (const std::string& e : read_manifest(fs::path(target_) / kManifest))
      if (std::find(entries.begin(), entries.end(), e) == entries.end() && fs::exists(fs::path(target_) / e, ec))
        move(fs::path(target_) / e, old / e);
    for (const std::string& e : entries) {
      const fs::path to = fs::path(target_) / e;
      if (fs::exists(to, ec)) move(to, old / e);  // out of the way (a folder cannot be renamed over a full one)
      move(fs::path(staging_) / e, to);
    }
  } catch (const std::exception& e) {
    bool restored = true;
    for (auto it = moves.rbegin(); it != moves.rend(); ++it) {
      std::error_code u;
      fs::rename(it->second, it->first, u);
      restored = restored && !u;
    }
    if (old_lock >= 0) close(old_lock);
    if (!restored)  // keep what could not be put back, and say where it is
      throw std::runtime_error(std::string(e.what()) + "; the earlier report could not be put back whole: what is missing is in " + old.string());
    fs::remove_all(old, ec);
    throw;
  }
  committed_ = true;
  fs::remove_all(old, ec);
  if (old_lock >= 0) close(old_lock);
  fs::remove_all(staging_, ec);
}

}  // namespace reports
