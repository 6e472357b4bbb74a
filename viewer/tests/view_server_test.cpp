// The viewer's server on a port of its own: it keeps serving with a client that connects and
// never sends, one that asks for the stream and never reads, and a hundred connects and
// disconnects; it sends at most `rate` frames a second; bad requests get clear errors; a
// malformed run folder is refused naming the file; and over DDS, an agent whose status stops is
// shown silent within 0.5 s.

#include "wingswarm/viewer/view_server.hpp"

#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>
#include <wingswarm/msg/RcLinkHealthPubSubTypes.h>
#include <wingswarm/msg/StatePubSubTypes.h>
#include <wingswarm/msg/StatusPubSubTypes.h>
#include <wingswarm/msg/TrajectoryPubSubTypes.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <string>
#include <thread>

#include "wingswarm/dds/conversions.hpp"
#include "wingswarm/dds/participant.hpp"

// After Eigen: httplib.h brings <resolv.h>, whose _res macro breaks Eigen's headers.
#include <httplib.h>

namespace wingswarm::viewer {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// Three planes on a circle, moving with the steady clock: every frame differs from the last.
class CircleFrames : public FrameSource {
 public:
  Scene scene() const override {
    Scene s;
    s.source = "live";
    s.title = "test";
    s.planes = 3;
    return s;
  }
  Frame frame(double now) override {
    std::lock_guard<std::mutex> lock(mutex_);
    for (core::AgentId id = 1; id <= 3; ++id) {
      core::MeasuredState s;
      s.agent_id = id;
      s.stamp = now;
      const double a = now + 2.0 * id;
      s.p_W = {2.0 * std::cos(a), 2.0 * std::sin(a), 2.0};
      swarm_.on_state(s);
    }
    return swarm_.frame(now);
  }
  std::string control(const std::map<std::string, std::string>&, double) override {
    return "no controls";
  }

 private:
  std::mutex mutex_;
  LiveSwarm swarm_{LiveSettings{}};
};

// The server's settings on a free port of the kernel's choice.
ServerSettings on_any_port() {
  ServerSettings s;
  s.port = 0;
  return s;
}

int connect_to(int port, int receive_buffer = 0) {
  const int s = socket(AF_INET, SOCK_STREAM, 0);
  if (receive_buffer > 0)
    setsockopt(s, SOL_SOCKET, SO_RCVBUF, &receive_buffer, sizeof receive_buffer);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(s, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    close(s);
    return -1;
  }
  return s;
}

void send_text(int s, const std::string& text) {
  ASSERT_EQ(send(s, text.data(), text.size(), MSG_NOSIGNAL), static_cast<ssize_t>(text.size()));
}

// Events a client reads from /api/stream in `seconds`.
int events_in(int port, double seconds) {
  httplib::Client client("127.0.0.1", port);
  client.set_read_timeout(2, 0);
  int events = 0;
  const auto until = Clock::now() + std::chrono::duration<double>(seconds);
  std::string pending;
  client.Get("/api/stream", [&](const char* data, std::size_t n) {
    pending.append(data, n);
    for (std::size_t at; (at = pending.find("\n\n")) != std::string::npos;) {
      if (pending.rfind("data: ", 0) == 0) ++events;
      pending.erase(0, at + 2);
    }
    return Clock::now() < until;
  });
  return events;
}

TEST(ViewServer, KeepsServingWithSilentClientsAndAHundredConnectsAndDisconnects) {
  signal(SIGPIPE, SIG_IGN);
  CircleFrames frames;
  ServerSettings settings = on_any_port();
  settings.write_timeout = 1.0;
  ViewServer server(frames, settings);
  const int port = server.port();

  // One client connects and never sends a request; another asks for the stream and never
  // reads what it gets (a small receive window, so that the server's writes block soon).
  const int mute = connect_to(port);
  ASSERT_GE(mute, 0);
  const int deaf = connect_to(port, 4096);
  ASSERT_GE(deaf, 0);
  send_text(deaf, "GET /api/stream HTTP/1.1\r\nHost: x\r\n\r\n");

  // A hundred clients connect and go: half without a word, half after asking for the stream
  // and reading a little of it.
  for (int i = 0; i < 100; ++i) {
    const int s = connect_to(port);
    ASSERT_GE(s, 0) << "connect " << i;
    if (i % 2 == 1) {
      send_text(s, "GET /api/stream HTTP/1.1\r\nHost: x\r\n\r\n");
      char buf[256];
      ASSERT_GT(recv(s, buf, sizeof buf, 0), 0) << "stream " << i << " sent nothing";
    }
    close(s);
  }

  // The streams of those that went end at their next write: within a few frames every slot
  // but the deaf client's is free again.
  auto give_up = Clock::now() + std::chrono::seconds(3);
  while (server.stats().streams_open > 1 && Clock::now() < give_up) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_LE(server.stats().streams_open, 1) << "streams of closed connections stay open";
  // A normal client gets its frames, at most 30 a second.
  const int events = events_in(port, 2.0);
  EXPECT_GE(events, 20) << "a reading client starved";
  EXPECT_LE(events, 62) << "more than 30 frames a second";
  httplib::Client client("127.0.0.1", port);
  const auto scene = client.Get("/api/scene");
  ASSERT_TRUE(scene);
  EXPECT_EQ(scene->status, 200);

  // The deaf client is dropped once its writes time out; the streams of the hundred are gone.
  give_up = Clock::now() + std::chrono::seconds(30);
  while (server.stats().streams_open > 0 && Clock::now() < give_up) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_EQ(server.stats().streams_open, 0) << "a client that never reads is never dropped";
  // Every stream asked for was served or refused with 503 (the limit), none left hanging.
  const ServerStats stats = server.stats();
  EXPECT_EQ(stats.streams_opened + stats.streams_refused, 52u);
  close(mute);
  close(deaf);
  const auto again = client.Get("/api/frame");
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 200);
  EXPECT_NE(again->body.find("\"planes\""), std::string::npos);
}

TEST(ViewServer, RefusesStreamsBeyondItsLimitAndAnswersBadRequestsClearly) {
  CircleFrames frames;
  ServerSettings settings = on_any_port();
  settings.max_streams = 2;
  ViewServer server(frames, settings);
  const int port = server.port();
  httplib::Client client("127.0.0.1", port);

  std::array<int, 2> streams{};
  for (int& s : streams) {
    s = connect_to(port);
    send_text(s, "GET /api/stream HTTP/1.1\r\nHost: x\r\n\r\n");
    char buf[64];
    ASSERT_GT(recv(s, buf, sizeof buf, 0), 0);
  }
  const auto third = client.Get("/api/stream");
  ASSERT_TRUE(third);
  EXPECT_EQ(third->status, 503);
  EXPECT_NE(third->body.find("at most 2"), std::string::npos) << third->body;
  for (int s : streams) close(s);

  const auto missing = client.Get("/no/such/page");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404);
  const auto traversal = client.Get("/../../etc/passwd");
  ASSERT_TRUE(traversal);
  EXPECT_EQ(traversal->status, 404);
  const auto live_control = client.Post("/api/replay?play=1", "", "text/plain");
  ASSERT_TRUE(live_control);
  EXPECT_EQ(live_control->status, 400);
  EXPECT_NE(live_control->body.find("no controls"), std::string::npos);
  const auto big = client.Post("/api/replay", std::string(200 * 1024, 'x'), "text/plain");
  ASSERT_TRUE(big);
  EXPECT_EQ(big->status, 413);

  // Not HTTP at all.
  const int s = connect_to(port);
  send_text(s, "\x16\x03\x01 definitely not a request\r\n\r\n");
  char buf[512] = {};
  const ssize_t n = recv(s, buf, sizeof buf - 1, 0);
  close(s);
  ASSERT_GT(n, 0);
  EXPECT_NE(std::string(buf).find(" 400 "), std::string::npos) << buf;

  // Still serving: the page and three.js from Debian's package.
  const auto page = client.Get("/");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  EXPECT_NE(page->body.find("/three/three.min.js"), std::string::npos);
  const auto three = client.Get("/three/three.min.js");
  ASSERT_TRUE(three);
  EXPECT_EQ(three->status, 200);
  EXPECT_GT(three->body.size(), 100000u);
}

// A run folder whose truth.csv has a word where a number belongs.
std::string malformed_run(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("wingswarm_view_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  std::ofstream(d / "config.yaml") << "scenario: {name: box, planes: 1, duration: 1}\n";
  std::ofstream truth(d / "truth.csv");
  truth << "t,plane,x,y,z,roll,pitch,yaw,aileron,elevator,rudder,thrust,vx_B,vy_B,vz_B,wx_B,wy_B,"
           "wz_B,vx_W,vy_W,vz_W,wind_x,wind_y,wind_z\n";
  truth << "0.02,1,0,0,2,0,0,0,0,0,0,1,5,0,0,0,0,0,5,0,0,0,0,0\n";
  truth << "0.04,1,0.1,zero,2,0,0,0,0,0,0,1,5,0,0,0,0,0,5,0,0,0,0,0\n";
  return d.string();
}

TEST(ReplaySwarm, RefusesAMalformedRunFolderNamingTheFile) {
  const std::string dir = malformed_run("bad_truth");
  try {
    ReplaySwarm swarm(dir, ReplaySettings{});
    FAIL() << "a malformed truth.csv was accepted";
  } catch (const std::exception& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(dir + "/truth.csv"), std::string::npos) << what;
    EXPECT_NE(what.find(":3:"), std::string::npos) << "names the line: " << what;
  }
  fs::remove(fs::path(dir) / "truth.csv");
  try {
    ReplaySwarm swarm(dir, ReplaySettings{});
    FAIL() << "a run folder without truth.csv was accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("missing truth.csv"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

TEST(WingswarmView, ExitsWithAnErrorNamingTheFileOfAMalformedRunFolder) {
  const std::string dir = malformed_run("bad_cli");
  std::string output;
  FILE* p = popen((std::string(WINGSWARM_VIEW) + " " + dir + " --port 0 2>&1").c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), buf.size(), p) != nullptr) output += buf.data();
  const int status = pclose(p);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by a signal: " << output;
  EXPECT_EQ(WEXITSTATUS(status), 1) << output;
  EXPECT_NE(output.find("truth.csv"), std::string::npos) << output;
  EXPECT_EQ(output.find("terminate"), std::string::npos) << "an uncaught exception: " << output;
  fs::remove_all(dir);
}

// A DDS domain of this test's own (as the network tests choose theirs).
int test_domain(int offset) { return 20 + static_cast<int>((getpid() * 7 + offset) % 200); }

// The view's source and a participant of the swarm, on one domain of the test's own, over
// loopback UDP as `wingswarm fly` flies.
struct ViewAndSwarm {
  explicit ViewAndSwarm(int domain_offset, double silent_after = 0.3)
      : source(source_settings(domain_offset, silent_after)),
        swarm(swarm_settings(domain_offset)) {}
  static LiveSourceSettings source_settings(int domain_offset, double silent_after) {
    LiveSourceSettings s;
    s.domain = test_domain(domain_offset);
    s.profile = "wingswarm.loopback";
    s.model.silent_after = silent_after;
    return s;
  }
  static dds::ParticipantSettings swarm_settings(int domain_offset) {
    dds::ParticipantSettings s;
    s.domain_id = test_domain(domain_offset);
    s.profile = "wingswarm.loopback";
    return s;
  }
  LiveSource source;
  dds::Participant swarm;
};

TEST(LiveSource, ReadsStatePlanAndRcLinkOfEveryWriterWithoutWritingAnything) {
  ViewAndSwarm both(5);
  LiveSource& source = both.source;
  dds::Participant& world = both.swarm;
  // The real-time profiles of the swarm's writers: the viewer's readers must match them all.
  dds::Writer<msg::StatePubSubType> state(world, dds::topics::kState, dds::profiles::kState);
  dds::Writer<msg::TrajectoryPubSubType> plan(world, dds::topics::kTrajectory,
                                              dds::profiles::kTrajectory);
  dds::Writer<msg::RcLinkHealthPubSubType> rc(world, dds::topics::kRcLinkHealth,
                                              dds::profiles::kRcLinkHealth);
  core::MeasuredState s;
  s.agent_id = 2;
  s.stamp = 5.0;
  s.p_W = {1.0, -2.0, 2.5};
  s.euler_zyx = {0.0, 0.1, 1.5};
  core::SharedPlan p;
  p.agent_id = 2;
  p.sequence = 7;
  p.stamp = 5.0;
  p.start = 5.2;
  p.tube_radius = 0.4;
  for (int k = 0; k < 5; ++k) {
    p.knots.push_back({0.1 * k, Eigen::Vector3d(1.0 + 0.5 * k, -2.0, 2.5),
                       Eigen::Vector3d(5.0, 0.0, 0.0), Eigen::Vector3d::Zero()});
  }
  msg::RcLinkHealth link;
  link.agent_id(2);
  link.link_state(1);
  link.round_trip_time(0.004);
  // Best effort: the first samples may go before the readers have matched; write until seen.
  const auto give_up = Clock::now() + std::chrono::seconds(20);
  Frame f;
  while (Clock::now() < give_up) {
    state.write(dds::to_msg(s));
    plan.write(dds::to_msg(p));
    rc.write(link);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    f = source.frame(steady_seconds());
    if (f.planes.size() == 1 && f.planes[0].has_state && f.planes[0].plan_id != 0 &&
        f.planes[0].rc) {
      break;
    }
  }
  ASSERT_EQ(f.planes.size(), 1u);
  const PlaneView& v = f.planes[0];
  EXPECT_EQ(v.id, 2u);
  ASSERT_TRUE(v.has_state);
  EXPECT_NEAR((v.p_W - s.p_W).norm(), 0.0, 1e-9);
  EXPECT_NEAR(v.euler_zyx.z(), 1.5, 1e-9);
  ASSERT_NE(v.plan_id, 0u);
  ASSERT_EQ(v.plan.size(), 13u);  // 4 knot intervals of 3 points, and the last knot
  EXPECT_NEAR(v.plan.back().x(), 3.0, 1e-6);
  EXPECT_NEAR(v.tube_radius, 0.4, 1e-6);
  ASSERT_TRUE(v.rc.has_value());
  EXPECT_EQ(v.rc->link_state, 1);
  EXPECT_NEAR(v.rc->round_trip_time, 0.004, 1e-12);
  EXPECT_LT(v.rc->age, 1.0);
  EXPECT_DOUBLE_EQ(f.t, 5.0);
  // Read-only: the view's participant matched the world's state writer as a reader, and offers
  // no writer on any of the swarm's topics to readers created now that it is known.
  EXPECT_EQ(state.matched_participants().size(), 1u);
  const auto none = [](const auto&, const auto&) {};
  dds::Reader<msg::StatePubSubType> r1(world, dds::topics::kState, dds::profiles::kState, none);
  dds::Reader<msg::TrajectoryPubSubType> r2(world, dds::topics::kTrajectory,
                                            dds::profiles::kTrajectory, none);
  dds::Reader<msg::StatusPubSubType> r3(world, dds::topics::kStatus, dds::profiles::kStatus, none);
  dds::Reader<msg::RcLinkHealthPubSubType> r4(world, dds::topics::kRcLinkHealth,
                                              dds::profiles::kRcLinkHealth, none);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // a match would come at once
  EXPECT_TRUE(r1.matched_participants().empty());
  EXPECT_TRUE(r2.matched_participants().empty());
  EXPECT_TRUE(r3.matched_participants().empty());
  EXPECT_TRUE(r4.matched_participants().empty());
  EXPECT_GE(r1.matched_writers(), 1) << "the world's own state writer matches its reader";
}

TEST(LiveSource, ShowsAnAgentWhoseStatusStopsAsSilentWithinHalfASecond) {
  ViewAndSwarm both(3, 0.3);
  LiveSource& source = both.source;
  dds::Participant& agent = both.swarm;
  dds::Writer<msg::StatusPubSubType> writer(agent, dds::topics::kStatus, dds::profiles::kStatus);
  const auto give_up = Clock::now() + std::chrono::seconds(20);
  while (writer.matched_readers() < 1 && Clock::now() < give_up) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_GE(writer.matched_readers(), 1) << "the viewer's reader was not discovered";

  // Agent 1 reports every 0.1 s, as a real-time agent does, for a second.
  msg::Status m;
  m.agent_id(1);
  m.mode(1);
  m.attempt(1);
  auto last_write = Clock::now();
  for (int i = 0; i < 10; ++i) {
    m.stamp(dds::to_msg_time(0.1 * i));
    ASSERT_TRUE(writer.write(m));
    last_write = Clock::now();
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    const Frame f = source.frame(steady_seconds());
    ASSERT_EQ(f.planes.size(), 1u);
    EXPECT_FALSE(f.planes[0].silent) << "silent while reporting, sample " << i;
  }
  // Then it stops: silent within 0.5 s of its last status.
  double silent_after = -1.0;
  while (Clock::now() - last_write < std::chrono::seconds(2)) {
    if (source.frame(steady_seconds()).planes[0].silent) {
      silent_after = std::chrono::duration<double>(Clock::now() - last_write).count();
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_GT(silent_after, 0.0) << "never shown silent";
  EXPECT_LT(silent_after, 0.5);
  EXPECT_GT(silent_after, 0.2) << "shown silent while its status was fresh";
  const Frame f = source.frame(steady_seconds());
  ASSERT_TRUE(f.planes[0].status.has_value());
  EXPECT_EQ(f.planes[0].status->mode, 1) << "the last status stays shown";
}

}  // namespace
}  // namespace wingswarm::viewer
