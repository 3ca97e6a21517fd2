// One pose at a time, by ear: what hapticd-calibrate says and waits for, the hold cue, the
// reaction allowance and the capture window, all in sample time (a simulated glove runs the whole
// procedure faster than real time). Every wait counts from the end of what the user has heard
// (voice.hpp). The run around it (which poses, the solver's repeats, the hand-off) is
// walkthrough.hpp's.
#pragma once

#include <array>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>

#include "hapticd/calibration/capture.hpp"
#include "hapticd/calibration/profiles.hpp"
#include "hapticd/calibration/solver.hpp"
#include "hapticd/hand_model/sensors.hpp"
#include "prompter.hpp"
#include "sources.hpp"
#include "voice.hpp"

namespace hapticd::calibrate {

/// The source stopped sending (a glove gone, the daemon silent): what it said.
struct SourceError {
  std::string message;
};

/// How the run sounds: the settings of what is said and of the wait after the hold cue.
struct Pacing {
  bool brief = false;       ///< pose names only (a returning user)
  double reaction_s = 1.0;  ///< after the hold cue has been heard, before the capture opens
  /// The capture window: no still stretch within it and the pose was not held.
  double give_up_s = 10.0;
};

class Session {
 public:
  /// `glove` names the sensors in what is said (the one that kept moving).
  Session(SampleSource& src, Prompter& p, Voice& v, const calib::GloveProfile& glove,
          const calib::CaptureSettings& c, const Pacing& pacing, int max_attempts)
      : src_(src),
        p_(p),
        voice_(v),
        glove_(glove),
        capture_(c),
        pacing_(pacing),
        max_attempts_(max_attempts) {}

  [[nodiscard]] std::uint64_t now_ns() const { return now_ns_; }
  /// Sample time since the first sample (s).
  [[nodiscard]] double elapsed_s() const {
    return first_ns_ == 0 ? 0.0 : static_cast<double>(now_ns_ - first_ns_) / 1e9;
  }

  /// The timing log (--timing-log): one line per part the user waits through, in sample time
  /// from the first sample: "START\tEND\tKIND\tWHAT" (KIND say, cue, allow or capture).
  void set_timing_log(std::FILE* f) { log_ = f; }
  /// The log's last line, "END\tend\ttotal": the whole run in sample time.
  void log_end();

  /// The next sample; throws SourceError when the source stopped.
  RawSample sample();
  /// Lets `seconds` of sample time pass (the user listens, or moves).
  void wait(double seconds);
  /// Prints `shown` and says `spoken` (the same line unless given), until it has been heard.
  void say(const std::string& shown, const std::string& spoken = {});
  /// A cue: its earcon when the voice plays them, else its words; the words are printed either
  /// way, for the screen.
  void cue(Earcon e, const std::string& words);

  /// One pose: the instruction (`prompt`, or the pose's own with `label` and its place among
  /// `count`), the hold cue, the reaction allowance, then the capture window, in which the
  /// hand's stillness decides: a still stretch that a movement breaks starts again, until one
  /// is held or the window closes; a pose not held is repeated with what moved, up to the
  /// session's attempts. Empty when it was never held.
  std::optional<calib::PoseRaw> capture_pose(const calib::Pose& pose, int index, int count,
                                             const std::string& label = "Pose",
                                             const std::string& prompt = {});

 private:
  /// Reads the glove until the part the voice started last has been heard.
  void until_heard(const char* kind = nullptr, const std::string& what = {});
  /// From the next sample on, whether the hand leaves where it is now: a watched sensor (all
  /// but the wrist's two, as the capture) moving more than the capture's moved_spread_counts.
  void watch_from_here();
  void watch(const hand::RawCounts& raw);
  /// A new capture, started now.
  calib::PoseCapture fresh_capture() const;
  /// The reaction allowance after the hold cue, until `allow_end_ns`; the capture the window
  /// goes on with. `early`: a hand that moved since the instruction kept still within it (its
  /// stretch began there).
  calib::PoseCapture reaction_allowance(const calib::Pose& pose, std::uint64_t allow_end_ns,
                                        bool& early);
  /// The capture window until `close_ns`: held (kDone), or not.
  void capture_window(calib::PoseCapture& cap, std::uint64_t close_ns);
  void log(double t0, const char* kind, const std::string& what);

  std::FILE* log_ = nullptr;
  bool watching_ = false;
  bool moved_ = false;
  std::array<int, hand::kMaxSensors> lo_{};
  std::array<int, hand::kMaxSensors> hi_{};
  SampleSource& src_;
  Prompter& p_;
  Voice& voice_;
  const calib::GloveProfile& glove_;
  calib::CaptureSettings capture_;
  Pacing pacing_;
  int max_attempts_;
  std::uint64_t now_ns_ = 0;
  std::uint64_t first_ns_ = 0;
};

}  // namespace hapticd::calibrate
