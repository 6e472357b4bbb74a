// Flies a short simulated 3-plane box, runs `wingswarm report` on its run folder and checks the
// figures (valid PNGs) and the tables (their rows) of the Markdown report.

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "swarm_simulator.hpp"
#include "wingswarm/core/aircraft.hpp"

namespace wingswarm::analysis {
namespace {
namespace fs = std::filesystem;

const fs::path kRoot = fs::temp_directory_path() / "wingswarm_report_test";

struct Command {
  int exit_code = 0;
  std::string output;
};

// Runs a shell command, stdout and stderr together.
Command run(const std::string& command) {
  Command c;
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (p == nullptr) return {-1, "popen failed"};
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), buf.size(), p) != nullptr) c.output += buf.data();
  const int status = pclose(p);
  c.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return c;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A PNG: the 8-byte signature, then an IHDR chunk with nonzero width and height.
::testing::AssertionResult is_png(const fs::path& p) {
  const std::string b = slurp(p);
  if (b.size() < 33) return ::testing::AssertionFailure() << p << ": " << b.size() << " bytes";
  if (b.compare(0, 8, std::string("\x89PNG\r\n\x1a\n", 8)) != 0) {
    return ::testing::AssertionFailure() << p << ": no PNG signature";
  }
  if (b.compare(12, 4, "IHDR") != 0) return ::testing::AssertionFailure() << p << ": no IHDR";
  auto be32 = [&](std::size_t at) {
    return (static_cast<unsigned>(static_cast<unsigned char>(b[at])) << 24) |
           (static_cast<unsigned>(static_cast<unsigned char>(b[at + 1])) << 16) |
           (static_cast<unsigned>(static_cast<unsigned char>(b[at + 2])) << 8) |
           static_cast<unsigned>(static_cast<unsigned char>(b[at + 3]));
  };
  if (be32(16) == 0 || be32(20) == 0) {
    return ::testing::AssertionFailure() << p << ": zero width or height";
  }
  return ::testing::AssertionSuccess();
}

// Markdown tables by the heading above them: heading -> first cell of each data row.
std::map<std::string, std::vector<std::string>> tables(const std::string& markdown) {
  std::map<std::string, std::vector<std::string>> out;
  std::istringstream in(markdown);
  std::string heading;
  int row = 0;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("### ", 0) == 0) {
      heading = line.substr(4);
      row = 0;
      continue;
    }
    if (line.rfind("|", 0) != 0) {
      row = 0;
      continue;
    }
    ++row;
    if (row <= 2) continue;  // header and separator
    std::string cell = line.substr(1, line.find('|', 1) - 1);
    cell.erase(0, cell.find_first_not_of(' '));
    cell.erase(cell.find_last_not_of(' ') + 1);
    out[heading].push_back(cell);
  }
  return out;
}

bool contains(const std::vector<std::string>& v, const std::string& x) {
  for (const std::string& s : v) {
    if (s == x) return true;
  }
  return false;
}

class ReportOfAFlight : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    fs::remove_all(kRoot);
    fs::create_directories(kRoot);
    sim::SimConfig c = sim::SimConfig::defaults(core::default_aircraft_file());
    c.scenario.name = "box";
    c.scenario.planes = 3;
    c.scenario.duration = 12.0;
    c.seed = 1;
    c.out_dir = (kRoot / "box3").string();
    sim::run_simulation(c);
  }
  static void TearDownTestSuite() { fs::remove_all(kRoot); }
};

TEST_F(ReportOfAFlight, WritesEveryFigureAndTableAndFailsWhenTheRendererFails) {
  const fs::path out = kRoot / "report";
  const Command c = run(std::string(WINGSWARM_TOOL) + " report " + (kRoot / "box3").string() +
                        " --out " + out.string());
  ASSERT_EQ(c.exit_code, 0) << c.output;
  for (const std::string figure : {"trajectories_box3.png", "distances_box3.png",
                                   "tracking_ecdf.png", "cross_validation.png", "sed_box3.png"}) {
    EXPECT_TRUE(is_png(out / figure)) << figure;
  }
  ASSERT_TRUE(fs::is_regular_file(out / "report.html"));
  const std::string html = slurp(out / "report.html");
  EXPECT_NE(html.find("data:image/png;base64,"), std::string::npos);  // standalone
  EXPECT_NE(html.find("</html>"), std::string::npos);
  ASSERT_TRUE(fs::is_regular_file(out / "data" / "metrics.json"));

  const std::string md = slurp(out / "report.md");
  EXPECT_NE(md.find("0.61 m"), std::string::npos) << "crash distance from the aircraft's span";
  const auto t = tables(md);
  auto rows = [&](const std::string& heading) {
    const auto it = t.find(heading);
    return it == t.end() ? std::vector<std::string>{} : it->second;
  };
  EXPECT_TRUE(contains(rows("Distances and angle of attack"), "box3"));
  for (const std::string r : {"Fixed-Wing", "Quadcopter", "Ours (Approx)", "Ours TA (box3)"}) {
    EXPECT_TRUE(contains(rows("Swarm energy density"), r)) << r;
  }
  EXPECT_TRUE(contains(rows("Mass density"), "box3"));
  EXPECT_TRUE(contains(rows("Hoeffding bound"), "box3"));
  EXPECT_TRUE(contains(rows("Tracking error"), "box3"));
  EXPECT_TRUE(contains(rows("Events"), "box3"));
  EXPECT_TRUE(contains(rows("Events"), "paper (hardware, 3+ planes)"));
  EXPECT_TRUE(contains(rows("Runs"), "box3"));  // the run folder's name
  EXPECT_TRUE(contains(rows("Runs"), "total box3"));
  EXPECT_EQ(rows("Runs").size(), 2u);

  // The same run with a renderer that fails: the report fails with the renderer's message.
  const fs::path script = kRoot / "broken_renderer.py";
  std::ofstream(script) << "import sys\nsys.stderr.write('renderer broke on purpose\\n')\n"
                           "sys.exit(3)\n";
  const Command broken =
      run("WINGSWARM_REPORT_SCRIPT=" + script.string() + " " + std::string(WINGSWARM_TOOL) +
          " report " + (kRoot / "box3").string() + " --out " + (kRoot / "broken").string());
  EXPECT_NE(broken.exit_code, 0);
  EXPECT_NE(broken.output.find("renderer broke on purpose"), std::string::npos) << broken.output;
  EXPECT_NE(broken.output.find("exit code 3"), std::string::npos) << broken.output;
}

TEST(Report, AFolderWithoutARunIsAClearError) {
  const fs::path empty = fs::temp_directory_path() / "wingswarm_report_test_empty";
  fs::create_directories(empty);
  const Command c = run(std::string(WINGSWARM_TOOL) + " report " + empty.string());
  fs::remove_all(empty);
  EXPECT_NE(c.exit_code, 0);
  EXPECT_NE(c.output.find("missing config.yaml"), std::string::npos) << c.output;
}

}  // namespace
}  // namespace wingswarm::analysis
