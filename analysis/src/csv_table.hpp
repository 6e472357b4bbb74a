#pragma once
// Numeric CSV tables with a header line, as the run folder writes them (docs/run-folder.md).
// Every error names the file, the line and the column.

#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace wingswarm::analysis {

/// Bad input in a CSV file: what() starts with "<file>:<line>[:<column>]: ".
class CsvError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A table of numbers, stored by column. Empty fields and "nan" read as NaN, "inf" as infinity.
class CsvTable {
 public:
  CsvTable(std::string origin, std::vector<std::string> header);

  const std::string& origin() const { return origin_; }
  const std::vector<std::string>& header() const { return header_; }
  std::size_t rows() const { return columns_.empty() ? 0 : columns_.front().size(); }
  bool has(const std::string& name) const;
  /// The values of column `name`. @throws CsvError naming the file if it has no such column.
  const std::vector<double>& column(const std::string& name) const;
  /// The file's line number of data row `row` (the header is line 1).
  std::size_t line_of(std::size_t row) const { return row + 2; }
  /// Fails with "<file>:<line of row>:<column number> (column 'name'): what".
  [[noreturn]] void fail(std::size_t row, const std::string& name, const std::string& what) const;

  void append_row(const std::vector<double>& values);

 private:
  std::size_t index(const std::string& name) const;
  std::string origin_;
  std::vector<std::string> header_;
  std::vector<std::vector<double>> columns_;
};

/// What a reader asks of a table.
struct CsvSchema {
  std::vector<std::string> required;  ///< columns that must be present
  std::vector<std::string> finite;    ///< columns (also required) whose every value must be finite
};

/// Parses CSV text; `origin` names it in errors.
/// @throws CsvError for an empty text, a row with the wrong number of fields, a field that is not
/// a number, a missing required column or a non-finite value in a `finite` column.
CsvTable parse_csv(std::string_view text, const std::string& origin, const CsvSchema& schema = {});

/// Reads and parses a file. @throws CsvError if it cannot be read, or as parse_csv.
CsvTable read_csv(const std::string& path, const CsvSchema& schema = {});

}  // namespace wingswarm::analysis
