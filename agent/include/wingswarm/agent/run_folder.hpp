#pragma once
// A run folder: CSV files written row by row and flushed regularly, so that an interrupted run
// keeps what it had (docs/run-folder.md describes every file and column).

#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

namespace wingswarm::agent {

class RunFolder {
 public:
  RunFolder() = default;
  /// Creates the directory. @throws std::runtime_error naming it if it cannot be created.
  explicit RunFolder(const std::string& dir);

  bool enabled() const { return !dir_.empty(); }
  /// Whether name.csv is open.
  bool has(const std::string& name) const { return files_.count(name) != 0; }
  const std::string& dir() const { return dir_; }

  /// Opens name.csv with its header line. @throws std::runtime_error if it cannot be written.
  void open_csv(const std::string& name, const std::vector<std::string>& columns);
  /// Appends one row (numbers to 9 significant digits, %.9g; from 1e4 on to 16, so that times on an
  /// absolute clock keep microseconds); ignored when disabled.
  void row(const std::string& name, const std::vector<double>& values);
  /// Appends one row given as text (for rows mixing text and numbers).
  void text_row(const std::string& name, const std::string& line);
  /// Writes a whole text file (config.yaml, summary.yaml), atomically (a temporary, renamed).
  void write_file(const std::string& name, const std::string& text) const;
  void flush();

 private:
  std::string dir_;
  std::map<std::string, std::ofstream> files_;
};

}  // namespace wingswarm::agent
