// A report's folder written all or nothing: every file goes into a staging folder inside the
// target first; commit() then moves each entry into place (index.html last) and drops what an
// earlier report had there. Until commit, and when anything fails (commit included: its moves
// are undone), the target holds what it held before: no half-written report. Staging folders
// of killed runs are cleared the next time.
#pragma once

#include <string>
#include <vector>

namespace reports {

class OutputDir {
 public:
  // Creates the target (and its parents) when missing, and the staging folder in it. Throws
  // std::runtime_error naming the folder and the system's reason when it cannot be written.
  explicit OutputDir(const std::string& target);
  ~OutputDir();  // removes the staging folder unless committed
  OutputDir(const OutputDir&) = delete;
  OutputDir& operator=(const OutputDir&) = delete;

  // The staging path of a file of the report ("plots/dp.png"), its folders made.
  std::string path(const std::string& relative);
  // Writes a file of the report in full; throws std::runtime_error naming it on failure.
  void write(const std::string& relative, const std::string& content);
  // The report's files written so far (relative paths), and whether one exists.
  const std::vector<std::string>& files() const { return files_; }
  bool has(const std::string& relative) const;
  void add(const std::string& relative);  // a file written through path() by someone else

  // owned: the top-level names a report writes; an earlier report's entry of those names that
  // this one does not write goes too (no stale pictures of jobs no longer shown).
  void commit(const std::vector<std::string>& owned = {});
  const std::string& target() const { return target_; }
  const std::string& staging() const { return staging_; }

 private:
  std::string target_, staging_;
  std::vector<std::string> files_;
  bool committed_ = false;
};

}  // namespace reports
