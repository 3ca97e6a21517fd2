// hapticd-calibrate's run once its source, voice and profiles are set up (main.cpp does that):
// the opening sentence, each pose of the profile (session.hpp), the poses the solver names done
// again (one sentence per pose, its first reason and how many other sensors agree), the
// opposition touches, the file saved, and with the daemon as the source the hand-off of the new
// calibration to it.
#pragma once

#include <string>
#include <vector>

#include "exit_codes.hpp"
#include "hapticd/calibration/profiles.hpp"
#include "hapticd/calibration/solver.hpp"
#include "hapticd/hand_model/kinematics.hpp"
#include "session.hpp"
#include "sources.hpp"

namespace hapticd::calibrate {

/// What the run is of, as the command line and the source decided it.
struct RunSettings {
  std::string user;
  std::string hand;      ///< "right" or "left"
  std::string out_path;  ///< where the calibration is written (atomically)
  calib::Method method = calib::Method::kWeighted;
  hand::HandGeometry geometry;  ///< the user's hand, for the opposition step
  bool brief = false;           ///< a returning user's run: pose names only
  bool opposition = false;      ///< the thumb-to-fingertip touches after the poses
  /// Say (on screen) that an 18-sensor glove gets no touches, as they would not help.
  bool no_touches_18 = false;
  bool hand_off = true;  ///< with the daemon as the source: ask it to switch to the new file
  int max_repeats = 2;   ///< rounds of repeating the poses the solver names
};

class Walkthrough {
 public:
  /// `daemon`: the source when it is the running daemon (the hand-off), else null.
  Walkthrough(const RunSettings& run, const calib::PoseProfile& profile,
              const calib::GloveProfile& glove, SampleSource& source, DaemonSource* daemon,
              Session& session, Prompter& prompter, Voice& voice)
      : run_(run),
        profile_(profile),
        glove_(glove),
        source_(source),
        daemon_(daemon),
        session_(session),
        prompter_(prompter),
        voice_(voice) {}

  /// The whole run; the process exit status. Every way it ends is said: a source that stops,
  /// a pose never held, a solve that fails, a refused hand-off.
  int run();

 private:
  int run_steps();
  void opening();
  /// Captures `pose` (its place `index` in the profile) into caps_, replacing an earlier one.
  bool do_pose(const calib::Pose& pose, int index);
  /// The poses the solver named, said and done again, up to max_repeats rounds; the last solve.
  bool repeat_named_poses(calib::SolveResult& res);
  /// The opposition touches; `res` refined by them when that solve succeeds.
  bool touches(calib::SolveResult& res);
  /// Saves the calibration and says so (the largest residual on the screen).
  void save(calib::Calibration& cal);
  /// Hands the saved calibration to the daemon and says what it answered.
  int hand_off(const calib::Calibration& cal);
  /// A line after the glove reading is over (the hand-off, an error): printed, said, waited for.
  void tell(const std::string& line);
  [[nodiscard]] int pose_count() const { return static_cast<int>(profile_.poses.size()); }

  const RunSettings& run_;
  const calib::PoseProfile& profile_;
  const calib::GloveProfile& glove_;
  SampleSource& source_;
  DaemonSource* daemon_;
  Session& session_;
  Prompter& prompter_;
  Voice& voice_;
  std::vector<calib::PoseRaw> caps_;
};

}  // namespace hapticd::calibrate
