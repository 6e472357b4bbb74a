#include "clock_mapping.hpp"

#include <algorithm>
#include <cmath>

namespace wingswarm::mocap {

double ServerClockMapping::update(double server_transmit, double receipt, double drift) noexcept {
  const double bound = receipt - server_transmit;
  if (!std::isfinite(bound)) return offset_;
  if (!initialised_) {
    offset_ = bound;
    initialised_ = true;
  } else {
    const double elapsed = std::max(0.0, receipt - last_receipt_);
    const double crept = offset_ + (drift + settings_.max_drift) * elapsed;
    if (bound - crept > settings_.reset_threshold) {
      offset_ = bound;
      has_candidate_ = false;
    } else if (bound < crept - settings_.confirm) {
      if (has_candidate_ && std::abs(bound - candidate_) <= settings_.confirm) {
        // Two witnesses: the higher of them, in case one is a corrupted tick.
        offset_ = std::max(bound, candidate_);
        has_candidate_ = false;
      } else {
        candidate_ = bound;
        has_candidate_ = true;
        offset_ = crept;
      }
    } else {
      offset_ = std::min(crept, bound);
      has_candidate_ = false;
    }
  }
  last_receipt_ = receipt;
  return offset_;
}

}  // namespace wingswarm::mocap
