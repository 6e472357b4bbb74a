#include "clock_mapping.hpp"

#include <algorithm>
#include <cmath>

namespace wingswarm::mocap {

double ServerClockMapping::update(double server_transmit, double receipt, double drift) noexcept {
  const double bound = receipt - server_transmit;
  if (!std::isfinite(bound)) return offset_;
  const double elapsed = initialised_ ? std::max(0.0, receipt - last_receipt_) : 0.0;
  const double crept = offset_ + (drift + settings_.max_drift) * elapsed;
  // Two packets in a row far above the estimate: the server's clock started over.
  above_ = initialised_ && bound - crept > settings_.reset_threshold ? above_ + 1 : 0;
  if (above_ == 2) {
    count_ = 1;
    bounds_[0] = previous_bound_;
    initialised_ = false;
  }
  previous_bound_ = bound;
  bounds_[count_ % kWindow] = bound;
  ++count_;
  // The second smallest of the recent bounds (the only one while there is one).
  const std::size_t n = std::min(count_, kWindow);
  std::array<double, kWindow> sorted = bounds_;
  const auto first = sorted.begin();
  std::partial_sort(first, first + static_cast<std::ptrdiff_t>(std::min<std::size_t>(2, n)),
                    first + static_cast<std::ptrdiff_t>(n));
  const double witnessed = n >= 2 ? sorted[1] : sorted[0];
  offset_ = initialised_ ? std::min(crept, witnessed) : witnessed;
  initialised_ = true;
  last_receipt_ = receipt;
  return offset_;
}

}  // namespace wingswarm::mocap
