#include "hapticd/calibration/capture.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

#include "hapticd/common/names.hpp"

namespace hapticd::calib {
namespace {
constexpr double kNsPerS = 1e9;

// Index-ordered like CaptureStatus; literals, so .data() is NUL-terminated.
constexpr std::array<std::string_view, 5> kCaptureStatusNames = {
    "settling", "capturing", "done", "moved", "not settled",
};
static_assert(kCaptureStatusNames.size() ==
              static_cast<std::size_t>(CaptureStatus::kNotSettled) + 1);
}  // namespace

const char* capture_status_name(CaptureStatus s) noexcept {
  return common::name_at(kCaptureStatusNames, s).data();
}

PoseCapture::PoseCapture(const CaptureSettings& settings, int sensor_count)
    : settings_(settings), layout_(hand::layout_for(sensor_count)) {
  if (layout_ == nullptr) {
    throw std::invalid_argument("sensor count " + std::to_string(sensor_count) +
                                ": a glove has 18 or 22 sensors");
  }
  watched_.fill(true);
  watched_[static_cast<std::size_t>(hand::Sensor::kWristPitch)] = false;
  watched_[static_cast<std::size_t>(hand::Sensor::kWristYaw)] = false;
  samples_.reserve(4096);
}

void PoseCapture::start(std::uint64_t t_ns, std::uint64_t earliest_stretch_ns) {
  samples_.clear();
  earliest_stretch_ns_ = earliest_stretch_ns;
  stretch_begin_ = 0;
  start_ns_ = t_ns;
  last_ns_ = t_ns;
  have_sample_ = false;
  status_ = CaptureStatus::kSettling;
  estimate_.fill(0.0);
  spread_.fill(0.0);
}

double PoseCapture::elapsed_s() const noexcept {
  return static_cast<double>(last_ns_ - start_ns_) / kNsPerS;
}

double PoseCapture::progress() const noexcept {
  if (status_ == CaptureStatus::kDone) return 1.0;
  if (status_ != CaptureStatus::kCapturing) return 0.0;
  const double p =
      static_cast<double>(last_ns_ - stretch_start_ns_) / kNsPerS / settings_.capture_s;
  return std::clamp(p, 0.0, 1.0);
}

double PoseCapture::spread_from(std::size_t first) {
  spread_.fill(0.0);
  double worst = -1.0;
  for (int i = 0; i < layout_->count; ++i) {
    const auto idx = static_cast<std::size_t>(i);
    int lo = 1 << 30;
    int hi = -1;
    for (std::size_t k = first; k < samples_.size(); ++k) {
      lo = std::min<int>(lo, samples_[k].raw[idx]);
      hi = std::max<int>(hi, samples_[k].raw[idx]);
    }
    const hand::Sensor s = layout_->order[idx];
    const auto si = static_cast<std::size_t>(s);
    spread_[si] = hi >= lo ? hi - lo : 0;
    if (watched_[si] && spread_[si] > worst) {
      worst = spread_[si];
      worst_ = s;
    }
  }
  return worst;
}

void PoseCapture::finish() {
  std::vector<double> values;
  values.reserve(samples_.size() - stretch_begin_);
  for (int i = 0; i < layout_->count; ++i) {
    const auto idx = static_cast<std::size_t>(i);
    values.clear();
    for (std::size_t k = stretch_begin_; k < samples_.size(); ++k) {
      values.push_back(samples_[k].raw[idx]);
    }
    estimate_[static_cast<std::size_t>(layout_->order[idx])] =
        trimmed_mean(values, settings_.trim_fraction);
  }
  status_ = CaptureStatus::kDone;
}

CaptureStatus PoseCapture::feed(std::uint64_t t_ns, const hand::RawCounts& raw) {
  if (status_ != CaptureStatus::kSettling && status_ != CaptureStatus::kCapturing) return status_;
  if (have_sample_ && t_ns <= last_ns_) return status_;
  if (!have_sample_ && t_ns < start_ns_) return status_;
  have_sample_ = true;
  last_ns_ = t_ns;
  samples_.push_back(Sample{t_ns, raw});

  const auto window_ns = static_cast<std::uint64_t>(settings_.window_s * kNsPerS);
  if (status_ == CaptureStatus::kSettling) {
    // Drop samples older than the window (keep at most one before it to know it is covered).
    std::size_t first = 0;
    while (first + 1 < samples_.size() && t_ns - samples_[first + 1].t_ns >= window_ns)
      ++first;
    if (first > 0) samples_.erase(samples_.begin(), samples_.begin() + static_cast<long>(first));
    const bool covered = t_ns - samples_.front().t_ns >= window_ns;
    const double worst = spread_from(0);
    if (covered && worst <= settings_.still_spread_counts && t_ns >= earliest_stretch_ns_) {
      // Still over a whole window: the stretch starts now, judged against the window's samples.
      status_ = CaptureStatus::kCapturing;
      stretch_begin_ = samples_.size() - 1;
      stretch_start_ns_ = t_ns;
      return status_;
    }
    if (static_cast<double>(t_ns - start_ns_) / kNsPerS > settings_.timeout_s) {
      status_ = CaptureStatus::kNotSettled;
    }
    return status_;
  }
  // Capturing: the window before the stretch and the stretch itself must stay within the limit.
  const double worst = spread_from(0);
  if (worst > settings_.moved_spread_counts) {
    status_ = CaptureStatus::kMoved;
    return status_;
  }
  if (static_cast<double>(t_ns - stretch_start_ns_) / kNsPerS >= settings_.capture_s &&
      samples_.size() - stretch_begin_ >= 3) {
    finish();
  }
  return status_;
}

double trimmed_mean(std::vector<double>& values, double trim) {
  const std::size_t n = values.size();
  if (n == 0) return 0.0;
  std::sort(values.begin(), values.end());
  if (trim >= 0.5) {
    return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
  }
  auto cut = static_cast<std::size_t>(std::floor(std::max(0.0, trim) * static_cast<double>(n)));
  if (2 * cut >= n) cut = (n - 1) / 2;
  double sum = 0.0;
  for (std::size_t k = cut; k < n - cut; ++k)
    sum += values[k];
  return sum / static_cast<double>(n - 2 * cut);
}

}  // namespace hapticd::calib
