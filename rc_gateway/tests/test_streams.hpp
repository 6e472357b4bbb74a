#pragma once
// Helpers for the link tests: seeded byte streams of RC frames and a frame collector.

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "rc_shared/msp.hpp"
#include "rc_shared/ppm_relay.hpp"
#include "rc_shared/rc_frame.hpp"

namespace wingswarm::rc::testing {

/// The relay settings of the tests: 5 channels, arm channel 4, pulses clamped to [1000, 2000],
/// the default failsafe policy, failsafe pulses {1000, 1500, third_failsafe, 1500, disarmed}.
inline RelaySettings relay_settings(std::uint16_t third_failsafe = 1450) {
  RelaySettings s{};
  s.rules = {5, 4};
  const std::uint16_t failsafe[] = {1000, 1500, third_failsafe, 1500, kDisarmedPulse};
  for (std::uint8_t i = 0; i < kMaxChannels; ++i) {
    s.failsafe_pulses[i] = i < 5 ? failsafe[i] : 1500;
    s.safe_min[i] = 1000;
    s.safe_max[i] = 2000;
  }
  s.policy = default_failsafe_policy();
  return s;
}

/// Uniform integer in [lo, hi] from the raw engine output (same sequence on every platform).
inline std::uint32_t uniform(std::mt19937& rng, std::uint32_t lo, std::uint32_t hi) {
  return lo + static_cast<std::uint32_t>(rng() % (hi - lo + 1U));
}

/// An MSP_SET_RAW_RC frame's bytes for `pulses`.
inline std::vector<std::uint8_t> rc_frame_bytes(const std::vector<std::uint16_t>& pulses) {
  std::vector<std::uint8_t> out(kMspMaxFrameSize);
  out.resize(encode_set_raw_rc(pulses.data(), static_cast<std::uint8_t>(pulses.size()), out.data(),
                               out.size()));
  return out;
}

/// Random valid pulses: count channels in [1000, 2000] with the arm channel armed or disarmed.
inline std::vector<std::uint16_t> random_pulses(std::mt19937& rng, std::uint8_t count,
                                                std::uint8_t arm_channel) {
  std::vector<std::uint16_t> p(count);
  for (auto& x : p) x = static_cast<std::uint16_t>(uniform(rng, 1000, 2000));
  p[arm_channel] = (rng() & 1U) != 0 ? kArmedPulse : kDisarmedPulse;
  return p;
}

/// Channel values of a decoded MSP_SET_RAW_RC frame.
inline std::vector<std::uint16_t> pulses_of(const MspFrame& f) {
  std::vector<std::uint16_t> p(f.size / 2U);
  for (std::size_t i = 0; i < p.size(); ++i) {
    p[i] = static_cast<std::uint16_t>(f.payload[2 * i] | (f.payload[2 * i + 1] << 8));
  }
  return p;
}

/// n bytes of line noise of one kind: "random" bytes, "dollars" ('$' again and again), "text", or
/// (any other kind) back-to-back frames with their CRC wrong, made by `frame()`.
template <class Frame>
std::vector<std::uint8_t> garbage(const std::string& kind, std::size_t n, std::mt19937& rng,
                                  Frame frame) {
  std::vector<std::uint8_t> out;
  while (out.size() < n) {
    if (kind == "random") {
      out.push_back(static_cast<std::uint8_t>(rng()));
    } else if (kind == "dollars") {
      out.push_back('$');
    } else if (kind == "text") {
      for (char c : std::string("GET / HTTP/1.1\r\nHost: relay\r\n\r\n")) out.push_back(c);
    } else {
      std::vector<std::uint8_t> f = frame();
      f.back() ^= 0x5A;
      out.insert(out.end(), f.begin(), f.end());
    }
  }
  out.resize(n);
  return out;
}

}  // namespace wingswarm::rc::testing
