#include "csv_table.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>

namespace wingswarm::analysis {
namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> split_fields(std::string_view line) {
  std::vector<std::string_view> fields;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      fields.push_back(trim(line.substr(start)));
      return fields;
    }
    fields.push_back(trim(line.substr(start, comma - start)));
    start = comma + 1;
  }
}

// A field as a number: empty is NaN; from_chars also takes "nan" and "inf" in any case.
bool parse_number(std::string_view field, double* value) {
  if (field.empty()) {
    *value = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  if (field.front() == '+') field.remove_prefix(1);
  const char* end = field.data() + field.size();
  const auto [ptr, ec] = std::from_chars(field.data(), end, *value);
  if (ec == std::errc::result_out_of_range) {
    // Sub-normal or huge values: keep strtod's answer rather than failing.
    *value = std::strtod(std::string(field).c_str(), nullptr);
    return true;
  }
  return ec == std::errc() && ptr == end;
}

}  // namespace

CsvTable::CsvTable(std::string origin, std::vector<std::string> header)
    : origin_(std::move(origin)), header_(std::move(header)), columns_(header_.size()) {}

std::size_t CsvTable::index(const std::string& name) const {
  const auto it = std::find(header_.begin(), header_.end(), name);
  if (it == header_.end()) {
    throw CsvError(origin_ + ":1: missing column '" + name + "'");
  }
  return static_cast<std::size_t>(it - header_.begin());
}

bool CsvTable::has(const std::string& name) const {
  return std::find(header_.begin(), header_.end(), name) != header_.end();
}

const std::vector<double>& CsvTable::column(const std::string& name) const {
  return columns_[index(name)];
}

void CsvTable::fail(std::size_t row, const std::string& name, const std::string& what) const {
  std::ostringstream m;
  m << origin_ << ':' << line_of(row) << ':' << index(name) + 1 << " (column '" << name
    << "'): " << what;
  throw CsvError(m.str());
}

void CsvTable::append_row(const std::vector<double>& values) {
  for (std::size_t c = 0; c < columns_.size(); ++c) columns_[c].push_back(values[c]);
}

CsvTable parse_csv(std::string_view text, const std::string& origin, const CsvSchema& schema) {
  std::size_t pos = 0;
  std::size_t line_number = 0;
  auto next_line = [&](std::string_view* line) {
    if (pos >= text.size()) return false;
    const std::size_t nl = text.find('\n', pos);
    const std::size_t end = nl == std::string_view::npos ? text.size() : nl;
    *line = text.substr(pos, end - pos);
    if (!line->empty() && line->back() == '\r') line->remove_suffix(1);
    pos = end + 1;
    ++line_number;
    return true;
  };

  std::string_view line;
  if (!next_line(&line) || trim(line).empty()) {
    throw CsvError(origin + ":1: empty file (a header line of column names is expected)");
  }
  std::vector<std::string> header;
  for (std::string_view f : split_fields(line)) {
    if (f.empty()) {
      throw CsvError(origin + ":1:" + std::to_string(header.size() + 1) + ": empty column name");
    }
    double ignored = 0.0;
    if (parse_number(f, &ignored)) {
      throw CsvError(origin + ":1:" + std::to_string(header.size() + 1) +
                     ": header expected, found the number '" + std::string(f) + "'");
    }
    header.emplace_back(f);
  }
  CsvTable table(origin, header);
  for (const std::string& name : schema.required) table.column(name);
  for (const std::string& name : schema.finite) table.column(name);

  std::vector<double> values(header.size());
  while (next_line(&line)) {
    if (trim(line).empty()) continue;
    const std::vector<std::string_view> fields = split_fields(line);
    if (fields.size() != header.size()) {
      throw CsvError(origin + ":" + std::to_string(line_number) + ": " +
                     std::to_string(fields.size()) + " fields, the header has " +
                     std::to_string(header.size()));
    }
    for (std::size_t c = 0; c < fields.size(); ++c) {
      if (!parse_number(fields[c], &values[c])) {
        throw CsvError(origin + ":" + std::to_string(line_number) + ":" + std::to_string(c + 1) +
                       " (column '" + header[c] + "'): not a number: '" + std::string(fields[c]) +
                       "'");
      }
    }
    table.append_row(values);
  }
  for (const std::string& name : schema.finite) {
    const std::vector<double>& col = table.column(name);
    for (std::size_t r = 0; r < col.size(); ++r) {
      if (!std::isfinite(col[r]))
        table.fail(r, name, "must be finite, is " + std::to_string(col[r]));
    }
  }
  return table;
}

CsvTable read_csv(const std::string& path, const CsvSchema& schema) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CsvError(path + ": cannot be read");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return parse_csv(buffer.str(), path, schema);
}

}  // namespace wingswarm::analysis
