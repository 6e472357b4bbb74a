// The gateway in real time against a relay played by the relay firmware's own code, through a
// pseudo-terminal pair (openpty): frames decode to the calibrated pulses, CRC-valid, at 50 Hz;
// acknowledgements give link health; when commands stop, hold and failsafe follow at both ends.
// Real time is used only here, where the rate itself is measured; every wait is bounded.

#include <gtest/gtest.h>
#include <poll.h>
#include <pty.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>
#include <vector>

#include "rc_shared/ppm_relay.hpp"
#include "test_streams.hpp"
#include "wingswarm/rc/gateway_runner.hpp"

namespace wingswarm::rc {
namespace {

using Clock = std::chrono::steady_clock;

std::uint64_t now_us() { return GatewayRunner::now_us(); }

RelaySettings relay_settings() { return testing::relay_settings(1500); }

bool relay_filter(const MspFrame& frame, void* /*context*/) {
  RcFrame parsed;
  return parse_set_raw_rc(frame, RcFrameRules{5, 4}, &parsed) == RcFrameError::kNone;
}

// The far end of the pseudo-terminal: bytes go through PpmRelay (the firmware's logic), which
// answers with acknowledgements; an independent decoder records each frame and its arrival.
class PtyRelay {
 public:
  struct Seen {
    std::uint64_t t_us;
    std::vector<std::uint16_t> pulses;
  };
  struct StateChange {
    std::uint64_t t_us;
    LinkState state;
  };

  explicit PtyRelay(int master)
      : master_(master), relay_(relay_settings()), observer_(10, &relay_filter) {
    thread_ = std::jthread([this](std::stop_token stop) { loop(stop); });
  }
  ~PtyRelay() {
    thread_.request_stop();
    thread_.join();
  }

  std::vector<Seen> seen() {
    std::lock_guard<std::mutex> lock(mutex_);
    return seen_;
  }
  std::vector<StateChange> changes() {
    std::lock_guard<std::mutex> lock(mutex_);
    return changes_;
  }
  MspDecoderStats observer_stats() {
    std::lock_guard<std::mutex> lock(mutex_);
    return observer_.stats();
  }
  LinkState state() {
    std::lock_guard<std::mutex> lock(mutex_);
    return relay_.state();
  }
  std::vector<std::uint16_t> outputs() {
    std::lock_guard<std::mutex> lock(mutex_);
    return {relay_.channels(), relay_.channels() + relay_.count()};
  }

 private:
  void loop(std::stop_token stop) {
    std::uint8_t buffer[512];
    while (!stop.stop_requested()) {
      pollfd p{master_, POLLIN, 0};
      const int r = ::poll(&p, 1, 1);  // 1 ms: the sketch's loop also runs update() continuously
      const ssize_t n =
          r > 0 && (p.revents & POLLIN) != 0 ? ::read(master_, buffer, sizeof(buffer)) : 0;
      std::vector<std::uint8_t> reply;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        const std::uint64_t t = now_us();
        const auto t32 = static_cast<std::uint32_t>(t);
        MspFrame f;
        for (ssize_t i = 0; i < n; ++i) {
          relay_.receive(buffer[i], t32);
          observer_.push(buffer[i]);
          while (observer_.poll(&f)) {
            Seen s{t, {}};
            for (std::size_t k = 0; k + 1 < f.size; k += 2) {
              s.pulses.push_back(
                  static_cast<std::uint16_t>(f.payload[k] | (f.payload[k + 1] << 8)));
            }
            seen_.push_back(s);
          }
        }
        relay_.update(t32);
        if (changes_.empty() || changes_.back().state != relay_.state())
          changes_.push_back({t, relay_.state()});
        std::uint8_t b;
        while (relay_.take_tx_byte(&b)) reply.push_back(b);
      }
      if (!reply.empty()) {
        const ssize_t w = ::write(master_, reply.data(), reply.size());
        (void)w;  // a full pty drops acknowledgements, as a real link may
      }
    }
  }

  int master_;
  std::mutex mutex_;
  PpmRelay relay_;
  MspDecoder observer_;
  std::vector<Seen> seen_;
  std::vector<StateChange> changes_;
  std::jthread thread_;
};

core::ActuatorCommand command(double stamp, bool armed) {
  core::ActuatorCommand c;
  c.agent_id = 9;
  c.stamp = stamp;
  c.throttle = 0.5;
  c.aileron = 0.25;
  c.elevator = -0.1;
  c.rudder = 0.05;
  c.armed = armed;
  c.mode = core::CommandMode::kTracking;
  return c;
}

// Default calibration (1000-2000 us over +-0.5 rad, throttle 1000-2000): the pulses expected.
const std::vector<std::uint16_t> kExpected = {1500, 1750, 1400, 1550, kArmedPulse};
const std::vector<std::uint16_t> kFailsafe = {1000, 1500, 1500, 1500, kDisarmedPulse};

class RcPtyLink : public ::testing::Test {
 protected:
  void SetUp() override {
    int master = -1;
    int slave = -1;
    ASSERT_EQ(::openpty(&master, &slave, nullptr, nullptr, nullptr), 0);
    master_ = master;
    GatewaySettings s;
    s.agent_id = 9;
    s.calibration = default_calibration();
    gateway_ = std::make_unique<RcGateway>(s);
    port_ = std::make_unique<SerialPort>(slave, s.baud, "pty");
    runner_ = std::make_unique<GatewayRunner>(*gateway_, *port_);
    relay_ = std::make_unique<PtyRelay>(master_);
    loop_ = std::jthread([this](std::stop_token stop) { runner_->run(stop); });
  }
  void TearDown() override {
    stop_gateway();
    relay_.reset();
    runner_.reset();
    port_.reset();
    if (master_ >= 0) ::close(master_);
  }
  void stop_gateway() {
    if (loop_.joinable()) {
      loop_.request_stop();
      loop_.join();
    }
  }
  // Commands at 50 Hz for `seconds` (paced by the clock: this is the agent's stream, not a wait
  // for the gateway); the first five are disarmed. Returns when the last one went out [us].
  std::uint64_t stream_commands(double seconds) {
    const auto start = Clock::now();
    auto next = start;
    std::uint64_t last = 0;
    for (int i = 0; Clock::now() - start < std::chrono::duration<double>(seconds); ++i) {
      runner_->submit(command(stamp_ += 0.02, i >= 5));
      last = now_us();
      next += std::chrono::milliseconds(20);
      std::this_thread::sleep_until(next);
    }
    return last;
  }

  int master_ = -1;
  double stamp_ = 0.0;
  std::unique_ptr<RcGateway> gateway_;
  std::unique_ptr<SerialPort> port_;
  std::unique_ptr<GatewayRunner> runner_;
  std::unique_ptr<PtyRelay> relay_;
  std::jthread loop_;
};

TEST_F(RcPtyLink, FramesDecodeToTheCalibratedPulsesCrcValidAt50Hz) {
  const std::uint64_t start = now_us();
  stream_commands(3.0);
  const std::uint64_t end = now_us();

  const auto seen = relay_->seen();
  const auto stats = relay_->observer_stats();
  EXPECT_EQ(stats.crc_errors, 0U);
  EXPECT_EQ(stats.garbage_bytes, 0U);
  EXPECT_EQ(stats.bad_headers, 0U);
  // Rate over the last two seconds (after start-up).
  const std::uint64_t from = start + 1000000;
  std::size_t in_window = 0;
  std::size_t armed_frames = 0;
  for (const auto& s : seen) {
    if (s.t_us >= from && s.t_us < end) ++in_window;
    ASSERT_EQ(s.pulses.size(), 5U);
    if (s.pulses[4] == kArmedPulse) {
      ++armed_frames;
      EXPECT_EQ(s.pulses, kExpected);
    } else {
      EXPECT_EQ(s.pulses, kFailsafe);
    }
  }
  const double rate = static_cast<double>(in_window) / (1e-6 * static_cast<double>(end - from));
  EXPECT_NEAR(rate, 50.0, 5.0) << in_window << " frames";
  EXPECT_GT(armed_frames, 100U);
  EXPECT_EQ(relay_->state(), LinkState::kArmed);
  EXPECT_EQ(relay_->outputs(), kExpected);

  const auto h = runner_->health();
  EXPECT_EQ(h.state, LinkState::kArmed);
  EXPECT_GE(h.frames_sent, seen.size());
  EXPECT_GE(h.frames_acknowledged + 3, h.frames_sent);
  EXPECT_GT(h.round_trip_time_s, 0.0);
  EXPECT_LT(h.round_trip_time_s, 0.020);
  EXPECT_GE(h.last_ack_age_s, 0.0);
  EXPECT_LT(h.last_ack_age_s, 0.100);
}

TEST_F(RcPtyLink, WhenCommandsStopTheGatewayHoldsThenSendsFailsafe) {
  const std::uint64_t last_command = stream_commands(1.0);
  // Watch the frames for a second (bounded), then read the state changes off them.
  std::this_thread::sleep_for(std::chrono::milliseconds(700));  // observation window, not a sync
  const auto seen = relay_->seen();
  std::uint64_t first_failsafe = 0;
  std::size_t held = 0;
  for (const auto& s : seen) {
    if (s.t_us <= last_command) continue;
    if (s.pulses[4] == kDisarmedPulse && first_failsafe == 0)
      first_failsafe = s.t_us - last_command;
    if (first_failsafe == 0) {
      EXPECT_EQ(s.pulses, kExpected) << "armed and hold frames repeat the last command";
      ++held;
    } else {
      EXPECT_EQ(s.pulses, kFailsafe);
    }
  }
  // Real-time bounds: 300 ms + one frame period + scheduling slack on a shared machine. The
  // exact bounds are checked on an injected clock in rc_gateway_test.
  EXPECT_GE(first_failsafe, 300000U);
  EXPECT_LE(first_failsafe, 300000U + 20000U + 60000U);
  EXPECT_GE(held, 13U);
  EXPECT_EQ(runner_->health().state, LinkState::kFailsafe);
  EXPECT_EQ(relay_->outputs(), kFailsafe);
}

TEST_F(RcPtyLink, WhenTheGatewayFallsSilentTheRelayHoldsThenFailsOnItsOwn) {
  stream_commands(1.0);
  ASSERT_EQ(relay_->state(), LinkState::kArmed);
  stop_gateway();  // the USB cable is pulled: no more frames at all
  std::this_thread::sleep_for(std::chrono::milliseconds(600));  // observation window
  const auto seen = relay_->seen();
  ASSERT_FALSE(seen.empty());
  const std::uint64_t last_frame = seen.back().t_us;
  std::uint64_t hold_after = 0;
  std::uint64_t failsafe_after = 0;
  for (const auto& c : relay_->changes()) {
    if (c.t_us < last_frame) continue;
    if (c.state == LinkState::kHold && hold_after == 0) hold_after = c.t_us - last_frame;
    if (c.state == LinkState::kFailsafe && failsafe_after == 0)
      failsafe_after = c.t_us - last_frame;
  }
  // The relay loop runs update() every millisecond or so: a few ms of slack.
  EXPECT_GE(hold_after, 100000U);
  EXPECT_LE(hold_after, 100000U + 20000U);
  EXPECT_GE(failsafe_after, 300000U);
  EXPECT_LE(failsafe_after, 300000U + 20000U);
  EXPECT_EQ(relay_->outputs(), kFailsafe);
}

TEST(RcSerialPort, RawModePassesEveryByteValueUnchangedBothWays) {
  int master = -1;
  int slave = -1;
  ASSERT_EQ(::openpty(&master, &slave, nullptr, nullptr, nullptr), 0);
  {
    SerialPort port(slave, 250000, "pty");
    std::vector<std::uint8_t> all(256);
    for (std::size_t i = 0; i < all.size(); ++i)
      all[i] = static_cast<std::uint8_t>(i);  // CR, LF, ^C, ^S, ...
    ASSERT_EQ(port.write(all.data(), all.size()), all.size());
    std::vector<std::uint8_t> got;
    const auto deadline = Clock::now() + std::chrono::seconds(5);
    while (got.size() < all.size() && Clock::now() < deadline) {
      pollfd p{master, POLLIN, 0};
      if (::poll(&p, 1, 100) > 0) {
        std::uint8_t b[512];
        const ssize_t n = ::read(master, b, sizeof(b));
        if (n > 0) got.insert(got.end(), b, b + n);
      }
    }
    EXPECT_EQ(got, all);
    ASSERT_EQ(::write(master, all.data(), all.size()), static_cast<ssize_t>(all.size()));
    got.clear();
    while (got.size() < all.size() && Clock::now() < deadline) {
      if (port.wait_readable(100)) {
        std::uint8_t b[512];
        const std::size_t n = port.read(b, sizeof(b));
        got.insert(got.end(), b, b + n);
      }
    }
    EXPECT_EQ(got, all);
  }
  ::close(master);
}

TEST(RcSerialPort, SomethingThatIsNotATerminalIsAClearError) {
  try {
    SerialPort port("/dev/null", 250000);
    FAIL() << "opened /dev/null as a serial port";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/null"), std::string::npos) << e.what();
  }
  EXPECT_THROW(SerialPort("/nonexistent/ttyUSB9", 250000), std::runtime_error);
}

}  // namespace
}  // namespace wingswarm::rc
