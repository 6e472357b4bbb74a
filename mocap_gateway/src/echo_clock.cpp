#include "echo_clock.hpp"

#include <algorithm>
#include <cmath>

namespace wingswarm::mocap {

std::uint64_t EchoClock::request(double now) noexcept {
  // A counter, not the clock: a value is answered once, so repeats and corrupted copies of an
  // answer find no request.
  const std::uint64_t value = next_++;
  outstanding_[value] = now;
  while (outstanding_.size() > settings_.outstanding) outstanding_.erase(outstanding_.begin());
  ++counters_.requests;
  return value;
}

void EchoClock::reset() noexcept {
  outstanding_.clear();
  samples_.clear();
  outliers_.clear();
  offset_ = 0.0;
  drift_ = 0.0;
}

double EchoClock::offset(double now) const noexcept { return offset_ + drift_ * (now - t_ref_); }

double EchoClock::best_round_trip() const noexcept {
  double best = 0.0;
  for (const Sample& s : samples_) best = best == 0.0 ? s.round_trip : std::min(best, s.round_trip);
  return best;
}

EchoVerdict EchoClock::answer(std::uint64_t value, double server_time, double now) noexcept {
  const auto it = outstanding_.find(value);
  if (it == outstanding_.end() || !std::isfinite(server_time) || now < it->second) {
    ++counters_.unknown;
    return EchoVerdict::kUnknown;
  }
  const double sent = it->second;
  outstanding_.erase(it);
  const Sample s{0.5 * (sent + now), 0.5 * (sent + now) - server_time, now - sent};
  if (s.round_trip > settings_.max_round_trip) {
    ++counters_.slow;
    return EchoVerdict::kSlow;
  }
  if (samples_.size() >= 2 && std::abs(s.offset - offset(s.t)) > settings_.outlier) {
    ++counters_.outliers;
    if (!outliers_.empty() && std::abs(s.offset - outliers_.back().offset) > settings_.outlier) {
      outliers_.clear();
    }
    outliers_.push_back(s);
    if (static_cast<int>(outliers_.size()) < settings_.restart_answers) {
      return EchoVerdict::kOutlier;
    }
    samples_.assign(outliers_.begin(), outliers_.end());
    outliers_.clear();
    ++counters_.restarts;
    fit();
    return EchoVerdict::kRestart;
  }
  outliers_.clear();
  samples_.push_back(s);
  while (samples_.size() > settings_.window) samples_.pop_front();
  ++counters_.used;
  fit();
  return EchoVerdict::kUsed;
}

void EchoClock::fit() noexcept {
  // Least squares over the answers whose round trip is within twice the best (and 1 ms) of it:
  // slow answers carry queueing delay on one leg, which biases their midpoint.
  const double limit = 2.0 * best_round_trip() + 1e-3;
  double n = 0.0, st = 0.0, so = 0.0;
  for (const Sample& s : samples_) {
    if (s.round_trip > limit) continue;
    n += 1.0;
    st += s.t;
    so += s.offset;
  }
  if (n == 0.0) return;
  t_ref_ = st / n;
  const double mean_offset = so / n;
  double stt = 0.0, sto = 0.0;
  for (const Sample& s : samples_) {
    if (s.round_trip > limit) continue;
    stt += (s.t - t_ref_) * (s.t - t_ref_);
    sto += (s.t - t_ref_) * (s.offset - mean_offset);
  }
  offset_ = mean_offset;
  // A slope needs a span: below a second, noise of the midpoints would dominate it.
  drift_ = n >= 3 && stt > 0.0 && samples_.back().t - samples_.front().t >= 1.0 ? sto / stt : 0.0;
}

}  // namespace wingswarm::mocap
