// The viewer's page in Debian's chromium, headless, as a person would see it: the replay of a
// one-process run, and the live view of a 3-agent lockstep flight started with `fly --view`
// (then the replay of the folder that flight left). Each takes a screenshot and checks that the
// canvas is not blank, that the scene holds one airframe per plane, that the status table has a
// row per agent, and that the page logged no error.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/file.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <future>
#include <string>
#include <thread>

#include "flight_test_support.hpp"
#include "headless_chromium.hpp"
#include "swarm_launcher.hpp"
#include "swarm_simulator.hpp"
#include "wingswarm/core/aircraft.hpp"
#include "wingswarm/core/yaml_config.hpp"
#include "wingswarm/viewer/view_server.hpp"

// After Eigen: httplib.h brings <resolv.h>, whose _res macro breaks Eigen's headers.
#include <httplib.h>

namespace wingswarm::viewer {
namespace {

namespace fs = std::filesystem;
using testing::HeadlessChromium;

constexpr int kWidth = 1600, kHeight = 900;
constexpr std::uint8_t kBackground[3] = {0x0d, 0x11, 0x17};

// A TCP port nobody listens on now (the kernel's choice for port 0).
int free_port() {
  const int s = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t n = sizeof a;
  getsockname(s, reinterpret_cast<sockaddr*>(&a), &n);
  close(s);
  return ntohs(a.sin_port);
}

// Where screenshots are kept for a person to look at.
std::string screenshot_path(const std::string& name) {
  const char* dir = std::getenv("WINGSWARM_BINARY_DIR");
  const fs::path d =
      fs::path(dir != nullptr ? dir : fs::temp_directory_path().string()) / "viewer_screenshots";
  fs::create_directories(d);
  return (d / (name + ".png")).string();
}

// What a person checks on the page once it shows the swarm.
void expect_page_shows_swarm(HeadlessChromium& page, int planes, const std::string& name) {
  ASSERT_TRUE(
      page.wait_for("document.body.dataset.ready === '1' && document.body.dataset.planes"
                    " === '" +
                        std::to_string(planes) + "'",
                    40.0))
      << "planes shown: " << page.evaluate("document.body.dataset.planes").dump()
      << ", frames: " << page.evaluate("document.body.dataset.frames").dump();
  // The plane objects of the three.js scene, counted in the page, one per plane.
  EXPECT_EQ(page.evaluate("document.body.dataset.planes").get<std::string>(),
            std::to_string(planes));
  const auto rows = page.evaluate(
      "Array.from(document.querySelectorAll('#status tbody tr')).map(r => r.dataset.agent)");
  ASSERT_EQ(rows.size(), static_cast<std::size_t>(planes)) << rows.dump();
  for (int i = 0; i < planes; ++i)
    EXPECT_EQ(rows[static_cast<std::size_t>(i)], std::to_string(i + 1));
  const std::string time = page.evaluate("document.getElementById('time').textContent");
  EXPECT_EQ(time.rfind("t = ", 0), 0u) << time;
  EXPECT_EQ(time.find("t = -"), std::string::npos) << "no time shown: " << time;
  const std::string closest = page.evaluate("document.getElementById('closest').textContent");
  EXPECT_NE(closest.find(" m"), std::string::npos) << "closest pair: " << closest;

  const std::string png = page.screenshot_png();
  std::ofstream(screenshot_path(name), std::ios::binary) << png;
  const testing::Image image = testing::decode_png(png);
  ASSERT_GT(image.width, 0);
  // The canvas fills the view, left of the status table.
  const auto rect = page.evaluate(
      "(() => { const r = document.querySelector('#view canvas').getBoundingClientRect();"
      " return [r.left, r.top, r.right, r.bottom].map(v => Math.round(v * devicePixelRatio)); "
      "})()");
  const int x0 = rect[0], y0 = rect[1], x1 = rect[2], y1 = rect[3];
  ASSERT_GT(x1 - x0, 400);
  const double area = static_cast<double>(x1 - x0) * (y1 - y0);
  const std::size_t drawn = testing::pixels_unlike(image, x0, y0, x1, y1, kBackground, 12);
  const std::size_t coloured = testing::coloured_pixels(image, x0, y0, x1, y1);
  EXPECT_GT(drawn / area, 0.01) << "the canvas is blank: " << drawn << " pixels drawn of " << area;
  EXPECT_GT(coloured, 200u) << "no planes, tubes or highlights drawn";
  EXPECT_TRUE(page.errors().empty()) << "console: " << nlohmann::json(page.console()).dump(1);
}

// The pid of agent `id` of the flight on `domain` (a grandchild of this test: fly started it).
pid_t agent_pid(int id, int domain) {
  for (const auto& entry : fs::directory_iterator("/proc")) {
    std::string cmdline = read_file((entry.path() / "cmdline").string());
    std::replace(cmdline.begin(), cmdline.end(), '\0', ' ');
    if (cmdline.find("wingswarm-agent --id " + std::to_string(id) + " ") != std::string::npos &&
        cmdline.find("--domain " + std::to_string(domain) + " ") != std::string::npos) {
      return static_cast<pid_t>(std::stol(entry.path().filename().string()));
    }
  }
  return -1;
}

// A 3-plane flight of the test's own with the live view beside it (`fly --view`), flown one at a
// time on this machine (others fly too: /tmp/wingswarm-flight.lock); stopped, and the lock
// released, when the test ends, however it ends.
class FlightWithView {
 public:
  FlightWithView(const std::string& name, const std::string& clock, int domain_offset,
                 const std::string& secure_dir = {}) {
    lock_ = open("/tmp/wingswarm-flight.lock", O_CREAT | O_RDWR, 0666);
    if (lock_ >= 0) flock(lock_, LOCK_EX);
    // 60 s of flight at most: the tests stop it once they have seen what they look for.
    options_ = fly_options(name, 3, 60.0, clock, test_domain(domain_offset));
    options_.secure_dir = secure_dir;
    options_.view_exe = WINGSWARM_VIEW;
    options_.view_port = free_port();
    flight_ = std::async(std::launch::async,
                         [this] { return analysis::fly_distributed(options_, stop_); });
  }
  ~FlightWithView() {
    try {
      finish();
    } catch (const std::exception&) {
      // The test has failed already, or reports fly's error through finish().
    }
    if (lock_ >= 0) close(lock_);
    fs::remove_all(options_.out_dir);
  }
  FlightWithView(const FlightWithView&) = delete;
  FlightWithView& operator=(const FlightWithView&) = delete;

  /// Waits until the view answers; false after 20 s.
  bool view_up() const {
    httplib::Client client("127.0.0.1", options_.view_port);
    for (int i = 0; i < 200; ++i) {
      if (client.Get("/api/scene")) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return false;
  }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(options_.view_port) + "/"; }
  const analysis::FlyOptions& options() const { return options_; }
  /// Stops the flight and waits for fly to end (its processes stopped, its folder merged).
  void finish() {
    stop_.store(true);
    if (flight_.valid()) flight_.get();
  }

 private:
  int lock_ = -1;
  analysis::FlyOptions options_;
  std::atomic<bool> stop_{false};
  std::future<analysis::FlySummary> flight_;
};

TEST(ViewerPage, ReplaysAOneProcessRunWithItsControls) {
  const std::string dir = fresh_dir("view_replay");
  sim::SimConfig c = sim::SimConfig::defaults(core::default_aircraft_file());
  c.scenario.name = "box";
  c.scenario.planes = 3;
  c.scenario.duration = 3.0;
  c.seed = 1;
  c.out_dir = dir;
  sim::run_simulation(c);

  auto swarm = std::make_shared<const ReplaySwarm>(dir, ReplaySettings{});
  // Paused half-way: the screenshot shows the planes in flight with their plans.
  ReplayFrames frames(swarm, 1.0, true, steady_seconds());
  frames.control({{"seek", "2.0"}}, steady_seconds());
  ServerSettings settings;
  settings.port = 0;
  ViewServer server(frames, settings);
  HeadlessChromium page(kWidth, kHeight, dir + "-chromium.log");
  page.open(server.url());
  expect_page_shows_swarm(page, 3, "replay");
  EXPECT_FALSE(page.evaluate("document.getElementById('replay').hidden").get<bool>());
  EXPECT_EQ(page.evaluate("document.getElementById('play').textContent"), "play");
  // The statuses of a one-process run come from its commands and plans: planes fly active.
  const auto modes = page.evaluate(
      "Array.from(document.querySelectorAll('#status tbody td.mode')).map(c => c.textContent)");
  for (const auto& m : modes) EXPECT_EQ(m, "active") << modes.dump();

  // Bad controls are refused with a message, and change nothing.
  httplib::Client client("127.0.0.1", server.port());
  for (const char* bad :
       {"speed=abc", "speed=0", "seek=nan", "play=2", "jump=1", "speed=2&speed=3"}) {
    const auto r = client.Post((std::string("/api/replay?") + bad).c_str(), "", "text/plain");
    ASSERT_TRUE(r) << bad;
    EXPECT_EQ(r->status, 400) << bad;
    EXPECT_FALSE(r->body.empty()) << bad;
  }
  // Play at 4x: the page's time moves on, as far as the run's end.
  page.evaluate(
      "document.getElementById('speed').value = '4';"
      "document.getElementById('speed').dispatchEvent(new Event('change'));"
      "document.getElementById('play').click(); true");
  ASSERT_TRUE(page.wait_for("document.getElementById('play').textContent === 'pause'", 5.0));
  ASSERT_TRUE(page.wait_for("parseFloat(document.getElementById('slider').value) > 2.4", 5.0))
      << page.evaluate("document.getElementById('slider').value").dump();
  // The slider seeks.
  page.evaluate(
      "const s = document.getElementById('slider'); s.value = '1.0';"
      "s.dispatchEvent(new Event('input')); true");
  ASSERT_TRUE(
      page.wait_for("parseFloat(document.getElementById('time').textContent.slice(4)) < 2", 5.0));
  EXPECT_TRUE(page.errors().empty()) << nlohmann::json(page.console()).dump(1);
  fs::remove_all(dir);
}

TEST(ViewerPage, ShowsALiveLockstepFlightStartedWithFlyViewAndThenItsReplay) {
  FlightWithView flight("view_live", "lockstep", 11);
  const analysis::FlyOptions& o = flight.options();
  ASSERT_TRUE(flight.view_up()) << "no view on port " << o.view_port;
  {
    HeadlessChromium page(kWidth, kHeight, o.out_dir + "-chromium.log");
    page.open(flight.url());
    expect_page_shows_swarm(page, 3, "live");
    // Every agent's status arrives: each row fresh, its mode one of the controller's.
    ASSERT_TRUE(
        page.wait_for("document.querySelectorAll('#status tbody tr.silent').length === 0", 20.0));
    const auto peers = page.evaluate(
        "Array.from(document.querySelectorAll('#status tbody tr')).map(r => "
        "r.cells[6].textContent)");
    for (const auto& p : peers) {
      EXPECT_NE(p.get<std::string>().find(": "), std::string::npos) << "no peers: " << peers.dump();
    }
    // The live page has no replay controls.
    EXPECT_TRUE(page.evaluate("document.getElementById('replay').hidden").get<bool>());
    EXPECT_TRUE(page.errors().empty()) << nlohmann::json(page.console()).dump(1);
  }
  flight.finish();
  // fly stopped the view with the flight and counted its CPU time.
  const core::ConfigNode processes =
      core::ConfigNode::load_file((fs::path(o.out_dir) / "processes.yaml").string());
  ASSERT_TRUE(processes.has("viewer"));
  EXPECT_EQ(processes["viewer"].number("exit"), 0.0);
  EXPECT_GT(processes["viewer"].number("cpu"), 0.0);

  // The folder the flight left replays: its status table is the world's status.csv.
  ASSERT_TRUE(fs::is_regular_file(fs::path(o.out_dir) / "status.csv"));
  auto swarm = std::make_shared<const ReplaySwarm>(o.out_dir, ReplaySettings{});
  EXPECT_TRUE(swarm->has_status_table());
  ReplayFrames frames(swarm, 1.0, true, steady_seconds());
  frames.control({{"seek", std::to_string(swarm->t_end() - 0.5)}}, steady_seconds());
  ServerSettings settings;
  settings.port = 0;
  ViewServer server(frames, settings);
  HeadlessChromium page(kWidth, kHeight, o.out_dir + "-chromium-replay.log");
  page.open(server.url());
  expect_page_shows_swarm(page, 3, "replay-distributed");
}

TEST(ViewerPage, ShowsAnAgentWhoseProcessDiesAsSilentWithinHalfASecond) {
  // Real time: every agent reports every 0.1 s; the world flies on without the dead one.
  FlightWithView flight("view_silent", "real", 13);
  const analysis::FlyOptions& o = flight.options();
  ASSERT_TRUE(flight.view_up()) << "no view on port " << o.view_port;
  {
    HeadlessChromium page(kWidth, kHeight, o.out_dir + "-chromium.log");
    page.open(flight.url());
    ASSERT_TRUE(
        page.wait_for("document.querySelectorAll('#status tbody tr').length === 3 &&"
                      " document.querySelectorAll('#status tbody tr.silent').length === 0",
                      60.0))
        << "every agent reporting";
    const pid_t victim = agent_pid(2, o.domain);
    ASSERT_GT(victim, 0) << "agent 2 not found";
    const auto killed = std::chrono::steady_clock::now();
    ASSERT_EQ(kill(victim, SIGKILL), 0);
    const std::string agent2_silent =
        "document.querySelector('#status tbody tr[data-agent=\"2\"]').classList.contains("
        "'silent')";
    ASSERT_TRUE(page.wait_for(agent2_silent, 5.0)) << "agent 2 never shown silent";
    const double after =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
    ::testing::Test::RecordProperty("silent_after_ms", static_cast<int>(after * 1000));
    // 0.5 s, and the test's own slack: its polls of the page are 0.1 s apart.
    EXPECT_LT(after, 0.6) << "agent 2 shown silent " << after << " s after it died";
    const std::string mode = page.evaluate(
        "document.querySelector('#status tbody tr[data-agent=\"2\"] td.mode')"
        ".textContent");
    EXPECT_EQ(mode.rfind("silent", 0), 0u) << mode;
    // The others still report.
    EXPECT_EQ(page.evaluate("document.querySelectorAll('#status tbody tr.silent').length"), 1);
    const std::string png = page.screenshot_png();
    std::ofstream(screenshot_path("silent"), std::ios::binary) << png;
    EXPECT_TRUE(page.errors().empty()) << nlohmann::json(page.console()).dump(1);
  }
  flight.finish();
}

TEST(LiveView, SeesASecureSwarmWithTheReadOnlyIdentityAndNothingWithout) {
  // The swarm's DDS Security material, made as a lab would make it.
  const std::string pki = fresh_dir("view_pki");
  const char* source = std::getenv("WINGSWARM_SOURCE_DIR");
  ASSERT_NE(source, nullptr);
  ASSERT_EQ(std::system(("bash " + std::string(source) + "/scripts/swarm_pki.sh create --out " +
                         pki + " --planes 3 > " + pki + ".log 2>&1")
                            .c_str()),
            0)
      << "swarm_pki.sh failed: see " << pki << ".log";
  // A viewer without the swarm's credentials, on the same domain.
  LiveSourceSettings outsider;
  outsider.domain = test_domain(17);
  outsider.profile = "wingswarm.loopback";
  const LiveSource plain(outsider);
  FlightWithView flight("view_secure", "lockstep", 17, pki);
  const analysis::FlyOptions& o = flight.options();
  ASSERT_EQ(o.domain, outsider.domain);

  // The view fly started (identity "recorder") shows every agent's status: it reads the planes'
  // partitions through the swarm's encryption. (States and plans follow once the swarm flies;
  // on a loaded machine the secure discovery may take longer than this test waits.)
  httplib::Client client("127.0.0.1", o.view_port);
  nlohmann::json frame;
  bool seen = false;
  for (int i = 0; i < 600 && !seen; ++i) {
    if (const auto r = client.Get("/api/frame"); r && r->status == 200) {
      frame = nlohmann::json::parse(r->body);
      int reporting = 0;
      for (const auto& p : frame["planes"])
        reporting += p["status"].is_null() || p["silent"] ? 0 : 1;
      seen = reporting == 3;
    }
    if (!seen) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_TRUE(seen) << "the secure view: " << frame.dump();
  // The outsider has seen nothing: it is not authenticated, and every topic is encrypted.
  EXPECT_EQ(plain.received(), 0u);
  EXPECT_TRUE(plain.frame(steady_seconds()).planes.empty());
  flight.finish();
  const std::string log = read_file(o.out_dir + "/view.log");
  EXPECT_NE(log.find("live, DDS domain"), std::string::npos) << log;
  fs::remove_all(pki);
}

}  // namespace
}  // namespace wingswarm::viewer
