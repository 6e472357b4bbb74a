#include "wingswarm/agent/run_folder.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <system_error>

namespace wingswarm::agent {

RunFolder::RunFolder(const std::string& dir) : dir_(dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  if (ec || !std::filesystem::is_directory(dir_)) {
    throw std::runtime_error("run folder " + dir_ + ": cannot create (" + ec.message() + ")");
  }
}

void RunFolder::open_csv(const std::string& name, const std::vector<std::string>& columns) {
  if (!enabled()) return;
  const std::string path = dir_ + "/" + name + ".csv";
  std::ofstream f(path);
  if (!f) throw std::runtime_error("run folder: cannot write " + path);
  for (std::size_t i = 0; i < columns.size(); ++i) f << (i ? "," : "") << columns[i];
  f << '\n';
  files_[name] = std::move(f);
}

void RunFolder::row(const std::string& name, const std::vector<double>& values) {
  if (!enabled()) return;
  std::ofstream& f = files_.at(name);
  char buf[32];
  for (std::size_t i = 0; i < values.size(); ++i) {
    // Nine significant digits; large numbers (times on an absolute clock, e.g. the system clock's
    // seconds in a lab) keep microseconds.
    std::snprintf(buf, sizeof buf, std::abs(values[i]) < 1e4 ? "%.9g" : "%.16g", values[i]);
    if (i) f << ',';
    f << buf;
  }
  f << '\n';
}

void RunFolder::text_row(const std::string& name, const std::string& line) {
  if (!enabled()) return;
  files_.at(name) << line << '\n';
}

void RunFolder::write_file(const std::string& name, const std::string& text) const {
  if (!enabled()) return;
  // Written beside and renamed over: a reader of the file (another process given it as its
  // scenario file, or a run interrupted mid-write) sees the old text or the new, never half.
  const std::string path = dir_ + "/" + name;
  const std::string partial = path + ".partial";
  {
    std::ofstream f(partial);
    if (!f || !(f << text) || !f.flush()) {
      throw std::runtime_error("run folder: cannot write " + partial);
    }
  }
  std::error_code e;
  std::filesystem::rename(partial, path, e);
  if (e) throw std::runtime_error("run folder: cannot rename " + partial + ": " + e.message());
}

void RunFolder::flush() {
  for (auto& [name, f] : files_) f.flush();
}

}  // namespace wingswarm::agent
