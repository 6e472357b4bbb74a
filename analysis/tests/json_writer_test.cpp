#include "json_writer.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <limits>
#include <string>

namespace wingswarm::analysis {
namespace {

std::string squeeze(std::string s) {
  std::string out;
  for (char c : s) {
    if (c != ' ' && c != '\n') out += c;
  }
  return out;
}

TEST(JsonWriter, NestsObjectsAndArraysWithCommasBetweenMembers) {
  JsonWriter j;
  j.begin_object()
      .value("a", 1)
      .value("b", std::uint64_t{2})
      .begin_array("c")
      .begin_object()
      .value("d", true)
      .end_object()
      .begin_object()
      .value("e", "x")
      .end_object()
      .end_array()
      .numbers("f", {0.5, 2.0})
      .end_object();
  EXPECT_EQ(squeeze(j.str()), R"({"a":1,"b":2,"c":[{"d":true},{"e":"x"}],"f":[0.5,2]})");
}

TEST(JsonWriter, NonFiniteNumbersBecomeNull) {
  JsonWriter j;
  j.begin_object()
      .value("inf", std::numeric_limits<double>::infinity())
      .value("nan", std::numeric_limits<double>::quiet_NaN())
      .numbers("v", {1.0, -std::numeric_limits<double>::infinity()})
      .end_object();
  EXPECT_EQ(squeeze(j.str()), R"({"inf":null,"nan":null,"v":[1,null]})");
}

TEST(JsonWriter, EscapesQuotesBackslashesAndControlCharacters) {
  JsonWriter j;
  j.begin_object().value("s", "a\"b\\c\nd\x01").end_object();
  EXPECT_EQ(j.str(), "{\n  \"s\": \"a\\\"b\\\\c\\nd\\u0001\"}");
}

TEST(JsonWriter, KeepsTenSignificantDigits) {
  JsonWriter j;
  j.begin_array().value("", 0.000263).value("", 2997.0 / 8117.0).end_array();
  EXPECT_EQ(squeeze(j.str()), "[0.000263,0.3692250832]");
}

}  // namespace
}  // namespace wingswarm::analysis
