#include "session.hpp"

#include <algorithm>
#include <limits>

namespace hapticd::calibrate {

void Session::log_end() {
  if (log_ != nullptr) std::fprintf(log_, "%.3f\tend\ttotal\n", elapsed_s());
}

RawSample Session::sample() {
  RawSample s;
  std::string err;
  if (!src_.next(s, err)) throw SourceError{err};
  if (first_ns_ == 0) first_ns_ = s.t_ns;
  now_ns_ = std::max(now_ns_, s.t_ns);
  if (watching_) watch(s.raw);
  return s;
}

void Session::watch_from_here() {
  lo_.fill(std::numeric_limits<int>::max());
  hi_.fill(std::numeric_limits<int>::min());
  moved_ = false;
  watching_ = true;
}

void Session::wait(double seconds) {
  if (now_ns_ == 0) sample();
  const std::uint64_t until = now_ns_ + static_cast<std::uint64_t>(seconds * 1e9);
  while (now_ns_ < until)
    sample();
}

void Session::until_heard(const char* kind, const std::string& what) {
  const double t0 = elapsed_s();
  while (voice_.busy(now_ns_))
    sample();
  log(t0, kind, what);
  const std::string notice = voice_.take_notice();
  if (!notice.empty()) p_.line(notice);
}

void Session::say(const std::string& shown, const std::string& spoken) {
  if (now_ns_ == 0) sample();
  p_.line(shown);
  const std::string& words = spoken.empty() ? shown : spoken;
  voice_.say(words, now_ns_);
  until_heard("say", words);
}

void Session::cue(Earcon e, const std::string& words) {
  if (now_ns_ == 0) sample();
  p_.line(words);
  const bool tone = voice_.earcon(e, now_ns_);
  if (!tone) voice_.say(words, now_ns_);
  until_heard("cue", tone ? (e == Earcon::kHold ? "(hold tone)" : "(captured tone)") : words);
}

calib::PoseCapture Session::fresh_capture() const {
  calib::PoseCapture cap(capture_, src_.sensor_count());
  cap.start(now_ns_);
  return cap;
}

calib::PoseCapture Session::reaction_allowance(const calib::Pose& pose, std::uint64_t allow_end_ns,
                                               bool& early) {
  // A hand that has left where it was when the instruction had been heard, and is still over the
  // stillness window after the hold cue, is in its new pose: its stretch may begin within the
  // allowance. A hand that has not moved gets the whole allowance first (it may not have started
  // yet), and the window only counts after it.
  const double allow_t0 = elapsed_s();
  calib::PoseCapture cap = fresh_capture();
  while (now_ns_ < allow_end_ns) {
    const auto s = sample();
    const auto st = cap.feed(s.t_ns, s.raw);
    if (st == calib::CaptureStatus::kCapturing && moved_) break;
    if (st != calib::CaptureStatus::kSettling) cap = fresh_capture();
  }
  early = cap.status() == calib::CaptureStatus::kCapturing;
  watching_ = false;
  log(allow_t0, "allow", pose.id + (early ? " moved, still" : ""));
  if (!moved_) cap = fresh_capture();
  return cap;
}

void Session::capture_window(calib::PoseCapture& cap, std::uint64_t close_ns) {
  for (;;) {
    const auto s = sample();
    cap.feed(s.t_ns, s.raw);
    const auto st = cap.status();
    if (st == calib::CaptureStatus::kCapturing) p_.progress(cap.progress());
    if (st == calib::CaptureStatus::kDone || now_ns_ >= close_ns ||
        st == calib::CaptureStatus::kNotSettled) {
      return;
    }
    if (st == calib::CaptureStatus::kMoved) {
      // Moved during the stretch: the stillness window starts again from here.
      p_.progress_done();
      cap = fresh_capture();
    }
  }
}

std::optional<calib::PoseRaw> Session::capture_pose(const calib::Pose& pose, int index, int count,
                                                    const std::string& label,
                                                    const std::string& prompt) {
  for (int attempt = 1; attempt <= max_attempts_; ++attempt) {
    if (!prompt.empty()) {
      say(prompt);  // a short step of its own (the opposition touches)
    } else if (pacing_.brief) {
      say(label + " " + std::to_string(index) + ", " + pose.name + ".");
    } else {
      say(label + " " + std::to_string(index) + " of " + std::to_string(count) + ", " + pose.name +
          (pose.say.empty() ? "." : ". " + pose.say));
    }
    src_.cue(pose.id, Cue::kInstruction);  // heard: a person starts to move now
    watch_from_here();
    cue(Earcon::kHold, "Hold still.");
    src_.cue(pose.id, Cue::kHold);
    const std::uint64_t allow_end_ns =
        now_ns_ + static_cast<std::uint64_t>(pacing_.reaction_s * 1e9);
    bool early = false;
    calib::PoseCapture cap = reaction_allowance(pose, allow_end_ns, early);
    const double capture_t0 = elapsed_s();
    if (early) p_.progress(cap.progress());
    capture_window(cap, allow_end_ns + static_cast<std::uint64_t>(pacing_.give_up_s * 1e9));
    log(capture_t0, "capture",
        pose.id + (cap.status() == calib::CaptureStatus::kDone ? " held" : " not held"));
    if (cap.status() == calib::CaptureStatus::kDone) {
      p_.progress(1.0);
      p_.bell();
      src_.cue(pose.id, Cue::kDone);
      cue(Earcon::kCaptured, "Done.");
      return calib::PoseRaw{pose.id, cap.estimate()};
    }
    const std::string who = glove_.sensor(cap.worst_sensor()).say;
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.0f", pacing_.give_up_s);
    say(std::string("Your hand did not keep still within ") + buf + " seconds: " + who +
        " kept moving. Let's do this pose again.");
  }
  say("Pose " + pose.id + " could not be measured after " + std::to_string(max_attempts_) +
      " tries.");
  return std::nullopt;
}

void Session::log(double t0, const char* kind, const std::string& what) {
  if (log_ == nullptr || kind == nullptr) return;
  std::fprintf(log_, "%.3f\t%.3f\t%s\t%s\n", t0, elapsed_s(), kind, what.c_str());
}

void Session::watch(const hand::RawCounts& raw) {
  const hand::SensorLayout* layout = hand::layout_for(src_.sensor_count());
  for (int i = 0; layout != nullptr && i < layout->count; ++i) {
    const hand::Sensor sensor = layout->order[static_cast<std::size_t>(i)];
    if (sensor == hand::Sensor::kWristPitch || sensor == hand::Sensor::kWristYaw) continue;
    const auto k = static_cast<std::size_t>(i);
    lo_[k] = std::min<int>(lo_[k], raw[k]);
    hi_[k] = std::max<int>(hi_[k], raw[k]);
    if (hi_[k] - lo_[k] > capture_.moved_spread_counts) moved_ = true;
  }
}

}  // namespace hapticd::calibrate
