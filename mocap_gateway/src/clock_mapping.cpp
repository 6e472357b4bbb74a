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
    const double paired = std::max(bound, previous_bound_);
    offset_ = paired - crept > settings_.reset_threshold ? paired : std::min(crept, paired);
  }
  previous_bound_ = bound;
  last_receipt_ = receipt;
  return offset_;
}

}  // namespace wingswarm::mocap
