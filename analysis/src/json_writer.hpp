#pragma once
// A small streaming JSON writer for the report's data file (non-finite numbers become null).

#include <cstdint>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

namespace wingswarm::analysis {

class JsonWriter {
 public:
  JsonWriter& begin_object(std::string_view key = {});
  JsonWriter& end_object();
  JsonWriter& begin_array(std::string_view key = {});
  JsonWriter& end_array();
  JsonWriter& value(std::string_view key, double v);
  JsonWriter& value(std::string_view key, std::uint64_t v);
  JsonWriter& value(std::string_view key, int v);
  JsonWriter& value(std::string_view key, bool v);
  JsonWriter& value(std::string_view key, std::string_view v);
  JsonWriter& value(std::string_view key, const char* v) { return value(key, std::string_view(v)); }
  JsonWriter& numbers(std::string_view key, const std::vector<double>& v);
  std::string str() const { return out_.str(); }

 private:
  void separator(std::string_view key);
  static std::string quote(std::string_view s);
  static std::string number(double v);
  std::ostringstream out_;
  std::vector<bool> first_;  ///< per open container: nothing written in it yet
};

}  // namespace wingswarm::analysis
