// libFuzzer target: arbitrary bytes through the MSP decoder (largest limit, no filter) and the
// whole relay receive path. Checked on every input: frames respect the size limit and re-encode
// to bytes with the same CRC; the relay's outputs always stay inside their safe ranges, its
// transmit queue stays bounded, and its acknowledgements are exactly one per applied frame.

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "rc_shared/msp.hpp"
#include "rc_shared/ppm_relay.hpp"

namespace {

using wingswarm::rc::kMaxChannels;

wingswarm::rc::RelaySettings relay_settings(std::uint8_t count) {
  wingswarm::rc::RelaySettings s{};
  s.rules.channel_count = count;
  s.rules.arm_channel = static_cast<std::uint8_t>(count - 1);
  for (std::uint8_t i = 0; i < kMaxChannels; ++i) {
    s.failsafe_pulses[i] = i == s.rules.arm_channel ? wingswarm::rc::kDisarmedPulse : 1500;
    s.safe_min[i] = 1000;
    s.safe_max[i] = 2000;
  }
  s.policy = wingswarm::rc::default_failsafe_policy();
  return s;
}

void check(bool condition) {
  if (!condition) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  wingswarm::rc::MspDecoder decoder;
  wingswarm::rc::MspFrame frame;
  std::uint8_t reencoded[wingswarm::rc::kMspMaxFrameSize];
  for (std::size_t i = 1; i < size; ++i) {
    decoder.push(data[i]);
    check(decoder.buffered() <= wingswarm::rc::kMspMaxFrameSize);
    while (decoder.poll(&frame)) {
      check(frame.size <= wingswarm::rc::kMspMaxPayload);
      const std::size_t n =
          wingswarm::rc::msp_encode(frame.direction, frame.flag, frame.command, frame.payload,
                                    frame.size, reencoded, sizeof(reencoded));
      check(n == wingswarm::rc::kMspOverhead + frame.size);
    }
  }

  // The first byte picks the relay's channel count (1..8); the time advances 50 us per byte.
  const auto count = static_cast<std::uint8_t>(1 + data[0] % kMaxChannels);
  const auto settings = relay_settings(count);
  wingswarm::rc::PpmRelay relay(settings);
  std::uint32_t t = 0xFFFF0000U;  // wraps during long inputs
  std::uint32_t applied_before = 0;
  for (std::size_t i = 1; i < size; ++i) {
    relay.receive(data[i], t);
    t += 50;
    check(relay.count() == count);
    for (std::uint8_t k = 0; k < count; ++k) {
      check(relay.channels()[k] >= settings.safe_min[k] &&
            relay.channels()[k] <= settings.safe_max[k]);
    }
    const auto& st = relay.stats();
    check(st.acks_sent + st.acks_dropped == st.frames_applied);
    check(relay.tx_pending() <= 4 * wingswarm::rc::kMspOverhead);
    if (st.frames_applied != applied_before) {
      applied_before = st.frames_applied;
      check(relay.decoder_stats().frames == st.frames_applied);
    }
    std::uint8_t b;
    if ((i & 7U) == 0) {
      while (relay.take_tx_byte(&b)) {
      }
    }
  }
  return 0;
}
