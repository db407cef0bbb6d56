// A report's folder written all or nothing: every file goes into a staging folder inside the
// target first; commit() then moves each entry into place (index.html last) and drops what an
// earlier report had there. Until commit, and when anything fails (commit included: its moves
// are undone), the target holds what it held before: no half-written report. Staging folders
// of runs that are gone (their lock is free, on whatever host) are cleared the next time.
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

  // Moves the report into place. What the earlier report wrote (the list it left in
  // .regolith-report-files) and this one does not goes too; anything else in the folder stays.
  void commit();
  const std::string& target() const { return target_; }
  const std::string& staging() const { return staging_; }

 private:
  std::string target_, staging_, tag_;  // tag: host, pid and a random number, unique to this run
  std::vector<std::string> files_;
  int lock_ = -1;  // held on the staging folder's .lock while this run lives
  bool committed_ = false;
};

}  // namespace reports
