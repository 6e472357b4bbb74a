#include "json_writer.hpp"

#include <cmath>
#include <cstdio>

namespace wingswarm::analysis {

void JsonWriter::separator(std::string_view key) {
  if (!first_.empty()) {
    if (!first_.back()) out_ << ',';
    first_.back() = false;
    out_ << '\n' << std::string(2 * first_.size(), ' ');
  }
  if (!key.empty()) out_ << quote(key) << ": ";
}

std::string JsonWriter::quote(std::string_view s) {
  std::string q = "\"";
  for (char c : s) {
    switch (c) {
      case '"':
        q += "\\\"";
        break;
      case '\\':
        q += "\\\\";
        break;
      case '\n':
        q += "\\n";
        break;
      case '\t':
        q += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
          q += buf;
        } else {
          q += c;
        }
    }
  }
  return q + "\"";
}

std::string JsonWriter::number(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

JsonWriter& JsonWriter::begin_object(std::string_view key) {
  separator(key);
  out_ << '{';
  first_.push_back(true);
  return *this;
}
JsonWriter& JsonWriter::end_object() {
  first_.pop_back();
  out_ << '}';
  return *this;
}
JsonWriter& JsonWriter::begin_array(std::string_view key) {
  separator(key);
  out_ << '[';
  first_.push_back(true);
  return *this;
}
JsonWriter& JsonWriter::end_array() {
  first_.pop_back();
  out_ << ']';
  return *this;
}
JsonWriter& JsonWriter::value(std::string_view key, double v) {
  separator(key);
  out_ << number(v);
  return *this;
}
JsonWriter& JsonWriter::value(std::string_view key, std::uint64_t v) {
  separator(key);
  out_ << v;
  return *this;
}
JsonWriter& JsonWriter::value(std::string_view key, int v) {
  separator(key);
  out_ << v;
  return *this;
}
JsonWriter& JsonWriter::value(std::string_view key, bool v) {
  separator(key);
  out_ << (v ? "true" : "false");
  return *this;
}
JsonWriter& JsonWriter::value(std::string_view key, std::string_view v) {
  separator(key);
  out_ << quote(v);
  return *this;
}
JsonWriter& JsonWriter::numbers(std::string_view key, const std::vector<double>& v) {
  separator(key);
  out_ << '[';
  for (std::size_t i = 0; i < v.size(); ++i) out_ << (i ? ", " : "") << number(v[i]);
  out_ << ']';
  return *this;
}

}  // namespace wingswarm::analysis
