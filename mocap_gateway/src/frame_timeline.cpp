#include "frame_timeline.hpp"

#include <algorithm>
#include <cmath>

namespace wingswarm::mocap {

double FrameTimeline::Chain::period() const noexcept {
  return last_n > first_n ? (last_s - first_s) / static_cast<double>(last_n - first_n) : 0.0;
}

double FrameTimeline::period() const noexcept { return has_base_ ? base_.period() : 0.0; }

double FrameTimeline::line_time(std::int64_t number) const noexcept {
  return base_.first_s + static_cast<double>(number - base_.first_n) * base_.period();
}

void FrameTimeline::reset() noexcept {
  has_base_ = false;
  base_ = Chain{};
  candidates_.fill(Chain{});
}

bool FrameTimeline::extends(const Chain& c, std::int64_t n, double s, double r) const noexcept {
  if (c.frames == 0 || n <= c.last_n) return false;
  const double dn = static_cast<double>(n - c.last_n);
  const double ds = s - c.last_s;
  // Frames may arrive late and in bursts, but not far off the pace of the server's clock.
  if (std::abs(ds - (r - c.last_r)) > settings_.max_lead) return false;
  if (c.frames == 1) {
    const double p = ds / dn;
    return p >= settings_.min_period && p <= settings_.max_period;
  }
  const double p = c.period();
  return std::abs(ds - dn * p) <= settings_.period_tolerance * p;
}

bool FrameTimeline::on_line_before(const Chain& c, std::int64_t n, double s) const noexcept {
  if (c.frames < 2 || n > c.last_n) return false;
  const double p = c.period();
  return std::abs((c.last_s - s) - static_cast<double>(c.last_n - n) * p) <=
         settings_.period_tolerance * p;
}

void FrameTimeline::append(Chain& c, std::int64_t n, double s, double r) noexcept {
  if (c.frames == 0) {
    c.first_n = n;
    c.first_s = s;
  }
  c.last_n = n;
  c.last_s = s;
  c.last_r = r;
  ++c.frames;
}

FrameVerdict FrameTimeline::check(std::int64_t n, double s, double r) noexcept {
  if (!std::isfinite(s) || !std::isfinite(r)) {
    ++counters_.implausible;
    return FrameVerdict::kImplausible;
  }
  if (has_base_) {
    if (extends(base_, n, s, r)) {
      append(base_, n, s, r);
      ++counters_.accepted;
      return FrameVerdict::kAccepted;
    }
    if (n == base_.last_n || on_line_before(base_, n, s)) {
      ++counters_.old;
      return FrameVerdict::kOld;
    }
  }
  // A candidate for a new time base: extend the chain it fits, else start one in place of the
  // chain heard from least recently.
  auto chain = std::find_if(candidates_.begin(), candidates_.end(),
                            [&](const Chain& c) { return extends(c, n, s, r); });
  if (chain == candidates_.end()) {
    chain = std::min_element(candidates_.begin(), candidates_.end(),
                             [](const Chain& a, const Chain& b) {
                               if ((a.frames == 0) != (b.frames == 0)) return a.frames == 0;
                               return a.last_r < b.last_r;
                             });
    *chain = Chain{};
  }
  append(*chain, n, s, r);
  const bool base_quiet = !has_base_ || r - base_.last_r > settings_.base_timeout;
  if (chain->frames >= settings_.confirm_frames && base_quiet) {
    base_ = *chain;
    has_base_ = true;
    candidates_.fill(Chain{});
    ++counters_.accepted;
    ++counters_.new_bases;
    return FrameVerdict::kNewBase;
  }
  if (has_base_) {
    ++counters_.implausible;
    return FrameVerdict::kImplausible;
  }
  ++counters_.acquiring;
  return FrameVerdict::kAcquiring;
}

}  // namespace wingswarm::mocap
