// libFuzzer target for the VRPN stream parser: the bytes of one TCP connection, fed whole and
// again in chunks whose sizes come from the input itself. Both must give the same poses and the
// same final status (a differential check of the reassembly), and nothing may read out of bounds.

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <span>
#include <vector>

#include "vrpn_protocol.hpp"

namespace vrpn = wingswarm::mocap::vrpn;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  // Even first byte: prepend a valid cookie so the fuzzer spends its time on message framing.
  std::vector<std::uint8_t> stream;
  if (data[0] % 2 == 0) {
    const auto cookie = vrpn::make_cookie();
    stream.assign(cookie.begin(), cookie.end());
  }
  stream.insert(stream.end(), data + 1, data + size);

  vrpn::StreamParser whole;
  std::vector<vrpn::TrackerPose> whole_poses;
  const auto whole_status = whole.feed(stream, whole_poses);

  vrpn::StreamParser chunked;
  std::vector<vrpn::TrackerPose> chunked_poses;
  auto status = vrpn::StreamStatus::kOk;
  std::size_t at = 0;
  for (std::size_t i = 0; at < stream.size(); ++i) {
    const std::size_t n = std::min<std::size_t>(stream.size() - at, 1 + data[i % size] % 97);
    status = chunked.feed(std::span(stream).subspan(at, n), chunked_poses);
    at += n;
  }
  if (status != whole_status || chunked_poses.size() != whole_poses.size()) std::abort();
  for (std::size_t i = 0; i < whole_poses.size(); ++i) {
    if (whole_poses[i].sender != chunked_poses[i].sender ||
        std::memcmp(whole_poses[i].position.data(), chunked_poses[i].position.data(),
                    sizeof(whole_poses[i].position)) != 0) {
      std::abort();
    }
  }
  if (whole.pending_bytes() > vrpn::kMaxMessageBytes + stream.size()) std::abort();
  return 0;
}
