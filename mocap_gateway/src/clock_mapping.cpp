#include "clock_mapping.hpp"

#include <algorithm>
#include <cmath>

namespace wingswarm::mocap {

double ServerClockMapping::update(double server_transmit, double receipt) noexcept {
  const double bound = receipt - server_transmit;
  if (!std::isfinite(bound)) return offset_;
  if (!initialised_) {
    offset_ = bound;
    initialised_ = true;
  } else {
    const double elapsed = std::max(0.0, receipt - last_receipt_);
    const double crept = offset_ + settings_.max_drift * elapsed;
    offset_ = bound - crept > settings_.reset_threshold ? bound : std::min(crept, bound);
  }
  last_receipt_ = receipt;
  return offset_;
}

}  // namespace wingswarm::mocap
