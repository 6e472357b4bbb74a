#include "csv_table.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

namespace wingswarm::analysis {
namespace {

// The message of the CsvError that `f` throws ("" if none).
template <class F>
std::string error_of(F f) {
  try {
    f();
  } catch (const CsvError& e) {
    return e.what();
  }
  return "";
}

TEST(CsvTable, ParsesColumnsByNameWithNanInfAndEmptyFields) {
  const CsvTable t = parse_csv("t,plane,err\n0.02,1,nan\n0.04,2,\n0.06,1,inf\n0.08,2,-1.5e-3\n",
                               "x.csv", {{"t", "plane"}, {"t"}});
  ASSERT_EQ(t.rows(), 4u);
  EXPECT_DOUBLE_EQ(t.column("t")[2], 0.06);
  EXPECT_DOUBLE_EQ(t.column("plane")[1], 2.0);
  EXPECT_TRUE(std::isnan(t.column("err")[0]));
  EXPECT_TRUE(std::isnan(t.column("err")[1]));
  EXPECT_TRUE(std::isinf(t.column("err")[2]));
  EXPECT_DOUBLE_EQ(t.column("err")[3], -1.5e-3);
  EXPECT_EQ(t.line_of(3), 5u);
}

TEST(CsvTable, AcceptsWindowsLineEndsSpacesAndABlankLastLine) {
  const CsvTable t = parse_csv("a, b\r\n1, 2\r\n +3 ,4\r\n\r\n", "w.csv");
  ASSERT_EQ(t.rows(), 2u);
  EXPECT_DOUBLE_EQ(t.column("b")[0], 2.0);
  EXPECT_DOUBLE_EQ(t.column("a")[1], 3.0);
}

TEST(CsvTable, ANonNumberNamesFileLineAndColumn) {
  const std::string e = error_of([] { parse_csv("a,b\n1,2\n3,x7\n", "run/truth.csv"); });
  EXPECT_NE(e.find("run/truth.csv:3:2 (column 'b'): not a number: 'x7'"), std::string::npos) << e;
}

TEST(CsvTable, ARowWithTheWrongFieldCountNamesTheLine) {
  const std::string e = error_of([] { parse_csv("a,b,c\n1,2,3\n4,5\n", "p.csv"); });
  EXPECT_NE(e.find("p.csv:3: 2 fields, the header has 3"), std::string::npos) << e;
  const std::string more = error_of([] { parse_csv("a,b\n1,2,3\n", "p.csv"); });
  EXPECT_NE(more.find("p.csv:2: 3 fields"), std::string::npos) << more;
}

TEST(CsvTable, AMissingRequiredColumnIsNamed) {
  const std::string e = error_of([] { parse_csv("t,x\n1,2\n", "k.csv", {{"t", "plane"}, {}}); });
  EXPECT_NE(e.find("k.csv:1: missing column 'plane'"), std::string::npos) << e;
  const CsvTable t = parse_csv("t,x\n1,2\n", "k.csv");
  EXPECT_FALSE(t.has("plane"));
  EXPECT_THROW(t.column("plane"), CsvError);
}

TEST(CsvTable, ANonFiniteValueInAFiniteColumnNamesLineAndColumn) {
  const std::string e = error_of([] {
    parse_csv("t,z\n0,1\n1,nan\n", "truth.csv", {{}, {"t", "z"}});
  });
  EXPECT_NE(e.find("truth.csv:3:2 (column 'z'): must be finite"), std::string::npos) << e;
  const std::string empty = error_of([] { parse_csv("t,z\n0,\n", "truth.csv", {{}, {"z"}}); });
  EXPECT_NE(empty.find("truth.csv:2:2"), std::string::npos) << empty;
}

TEST(CsvTable, AnEmptyFileOrAHeaderOfNumbersIsAnError) {
  EXPECT_NE(error_of([] { parse_csv("", "e.csv"); }).find("e.csv:1: empty file"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_csv("1,2\n3,4\n", "n.csv"); }).find("n.csv:1:1: header expected"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_csv("a,,c\n", "h.csv"); }).find("h.csv:1:2: empty column name"),
            std::string::npos);
}

TEST(CsvTable, AHeaderOnlyFileHasNoRows) {
  const CsvTable t = parse_csv("t,plane\n", "h.csv", {{"t"}, {"t"}});
  EXPECT_EQ(t.rows(), 0u);
  EXPECT_TRUE(t.column("t").empty());
}

TEST(CsvTable, AnUnreadableFileIsNamed) {
  const std::string e = error_of([] { read_csv("/nonexistent/dir/truth.csv"); });
  EXPECT_NE(e.find("/nonexistent/dir/truth.csv: cannot be read"), std::string::npos) << e;
}

TEST(CsvTable, ReadsAFile) {
  const std::string path =
      (std::filesystem::temp_directory_path() / "wingswarm_csv_table_test.csv").string();
  std::ofstream(path) << "a,b\n1,2\n";
  const CsvTable t = read_csv(path);
  EXPECT_EQ(t.origin(), path);
  EXPECT_DOUBLE_EQ(t.column("b")[0], 2.0);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace wingswarm::analysis
