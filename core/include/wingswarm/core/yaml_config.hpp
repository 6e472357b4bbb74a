#pragma once
// Helpers for reading validated configuration from YAML: every error names the file (origin),
// the key path and the offending value. Numbers may be written bare or as {value: x, source: s}
// where s is one of published, estimated, measured, derived.

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>

#include <stdexcept>
#include <string>
#include <vector>

namespace wingswarm::core {

/// A configuration error: file, key and the bad value are in what().
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A YAML node with the file it came from and its key path, for error messages.
class ConfigNode {
 public:
  ConfigNode(YAML::Node node, std::string origin, std::string path = "");

  /// Parses a whole document. @throws ConfigError on a syntax error.
  static ConfigNode parse(const std::string& text, const std::string& origin);
  /// Reads and parses a file. @throws ConfigError if it cannot be read or parsed.
  static ConfigNode load_file(const std::string& path);

  bool has(const std::string& key) const;
  /// The child `key`. @throws ConfigError if missing.
  ConfigNode operator[](const std::string& key) const;
  /// The child `key`, or an undefined node.
  ConfigNode optional(const std::string& key) const;
  bool defined() const { return node_.IsDefined() && !node_.IsNull(); }
  bool is_sequence() const { return node_.IsSequence(); }
  std::size_t size() const { return node_.size(); }
  ConfigNode at(std::size_t i) const;
  std::vector<std::string> keys() const;

  /// A finite number (bare or {value, source}). @throws ConfigError on a wrong type.
  double number() const;
  double number(const std::string& key) const { return (*this)[key].number(); }
  double number_or(const std::string& key, double fallback) const;
  /// A number with lo <= x <= hi. @throws ConfigError otherwise.
  double number_in(const std::string& key, double lo, double hi) const;
  double number_in_or(const std::string& key, double lo, double hi, double fallback) const;
  int integer_in_or(const std::string& key, int lo, int hi, int fallback) const;
  bool boolean_or(const std::string& key, bool fallback) const;
  std::string string() const;
  std::string string(const std::string& key) const { return (*this)[key].string(); }
  std::string string_or(const std::string& key, const std::string& fallback) const;
  /// A list of exactly n finite numbers (bare or under value:).
  Eigen::VectorXd vector(std::size_t n) const;
  Eigen::VectorXd vector(const std::string& key, std::size_t n) const { return (*this)[key].vector(n); }
  /// The source tag of a {value, source} number, or "" when written bare.
  std::string source() const;

  /// Throws ConfigError if any key of this map is not in `allowed` (catches typos).
  void expect_only(const std::vector<std::string>& allowed) const;

  /// Throws ConfigError for this node: "<origin>: <path>: <what> (value: <v>)".
  [[noreturn]] void fail(const std::string& what) const;

  const std::string& origin() const { return origin_; }
  const std::string& path() const { return path_; }
  const YAML::Node& yaml() const { return node_; }

 private:
  YAML::Node value_node() const;
  YAML::Node node_;
  std::string origin_;
  std::string path_;
};

}  // namespace wingswarm::core
