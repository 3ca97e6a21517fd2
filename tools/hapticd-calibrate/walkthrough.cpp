#include "walkthrough.hpp"

#include <algorithm>
#include <array>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <utility>

#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/calibration/opposition.hpp"
#include "hapticd/tools/utc.hpp"

namespace hapticd::calibrate {
namespace {

constexpr const char* kStopped = "Calibration stopped; nothing was saved.";

// "the thumb did not move" -> "The thumb did not move."
std::string sentence(std::string s) {
  if (!s.empty() && s[0] >= 'a' && s[0] <= 'z') s[0] = static_cast<char>(s[0] - 'a' + 'A');
  return s + ".";
}

/// The solver's issues naming pose `id`, as one sentence: the first reason, and how many other
/// sensors agree ("..., and 2 other sensors: repeat b1").
std::string repeat_sentence(const calib::SolveResult& res, const std::string& id) {
  const calib::SolveIssue* first = nullptr;
  int n_pose = 0;
  for (const auto& is : res.issues) {
    if (is.repeat_pose != id) continue;
    if (first == nullptr) first = &is;
    ++n_pose;
  }
  std::string msg = first->message;
  if (n_pose > 1) {
    const std::string tail = ": repeat " + id;
    if (msg.ends_with(tail)) msg.resize(msg.size() - tail.size());
    msg += ", and " + std::to_string(n_pose - 1) + " other sensor" + (n_pose > 2 ? "s" : "") + tail;
  }
  return sentence(msg);
}

}  // namespace

int Walkthrough::run() {
  try {
    return run_steps();
  } catch (const SourceError& e) {
    tell(std::string(daemon_ != nullptr ? "hapticd stopped sending glove data ("
                                        : "The glove stopped sending data (") +
         e.message + "). Nothing was saved.");
    return kExitSource;
  } catch (const std::exception& e) {
    tell(std::string("Calibration failed: ") + e.what() + ". Nothing was saved.");
    return kExitFailed;
  }
}

int Walkthrough::run_steps() {
  opening();
  for (int i = 0; i < pose_count(); ++i) {
    if (!do_pose(profile_.poses[static_cast<std::size_t>(i)], i + 1)) {
      session_.say(kStopped);
      return kExitFailed;
    }
  }
  calib::SolveResult res =
      calib::solve(profile_, glove_, caps_, run_.method, source_.sensor_count(), source_.bits());
  if (!repeat_named_poses(res)) {
    session_.say(kStopped);
    return kExitFailed;
  }
  if (!res.ok()) {
    for (const auto& is : res.issues)
      session_.say(sentence(is.message));
    session_.say("Calibration could not be completed; nothing was saved.");
    return kExitFailed;
  }
  if (run_.opposition && !touches(res)) {
    session_.say(kStopped);
    return kExitFailed;
  }
  save(res.calibration);
  if (daemon_ == nullptr || !run_.hand_off) return kExitOk;
  return hand_off(res.calibration);
}

void Walkthrough::opening() {
  const std::string hold_words =
      voice_.plays_earcons() ? "at the rising tone" : "at \"hold still\"";
  const std::string done_words = voice_.plays_earcons() ? "the bell" : "\"done\"";
  const std::string what =
      std::to_string(pose_count()) + " poses" + (run_.opposition ? ", then 3 touches" : "") + ".";
  if (run_.brief) {
    session_.say("Calibrating " + run_.user + "'s " + run_.hand + " hand: " + what);
  } else {
    session_.say("Calibrating " + run_.user + "'s " + run_.hand + " hand: " + what +
                 " Get into each pose as described; " + hold_words + ", keep still until " +
                 done_words + ".");
  }
  if (run_.no_touches_18) {
    prompter_.line(
        "No thumb-to-fingertip touches: on an 18-sensor glove they do not improve the "
        "calibration (--opposition does them anyway).");
  }
}

bool Walkthrough::do_pose(const calib::Pose& pose, int index) {
  auto got = session_.capture_pose(pose, index, pose_count());
  if (!got) return false;
  std::erase_if(caps_, [&](const calib::PoseRaw& c) { return c.pose == pose.id; });
  caps_.push_back(*got);
  return true;
}

bool Walkthrough::repeat_named_poses(calib::SolveResult& res) {
  for (int round = 0; round < run_.max_repeats && !res.ok(); ++round) {
    std::vector<std::string> again;
    for (const auto& is : res.issues) {
      if (std::find(again.begin(), again.end(), is.repeat_pose) == again.end()) {
        again.push_back(is.repeat_pose);
      }
    }
    for (const auto& id : again)
      session_.say(repeat_sentence(res, id));
    for (const auto& id : again) {
      const calib::Pose* pose = profile_.find(id);
      int index = 1;
      for (int i = 0; i < pose_count(); ++i) {
        if (profile_.poses[static_cast<std::size_t>(i)].id == id) index = i + 1;
      }
      if (pose == nullptr || !do_pose(*pose, index)) return false;
    }
    res =
        calib::solve(profile_, glove_, caps_, run_.method, source_.sensor_count(), source_.bits());
  }
  return true;
}

bool Walkthrough::touches(calib::SolveResult& res) {
  // The opposition step: contacts the poses do not give (docs/CALIBRATION.md). Not the little
  // finger: the hand model mostly cannot reach it, so that contact would mislead. The opening
  // sentence has given their count.
  session_.say(run_.brief ? "Now the touches." : "Now the touches, pad to pad.");
  const std::array<std::pair<const char*, hand::Finger>, 3> fingers = {{
      {"index", hand::Finger::kIndex},
      {"middle", hand::Finger::kMiddle},
      {"ring", hand::Finger::kRing},
  }};
  std::vector<calib::OppositionRaw> contacts;
  for (std::size_t k = 0; k < fingers.size(); ++k) {
    calib::Pose touch;
    touch.id = std::string("thumb-") + fingers[k].first;
    touch.name = std::string(fingers[k].first) + " fingertip";
    const auto got =
        session_.capture_pose(touch, static_cast<int>(k) + 1, static_cast<int>(fingers.size()),
                              "Touch", std::string("Thumb to ") + fingers[k].first + ".");
    if (!got) return false;
    contacts.push_back({fingers[k].second, got->raw});
  }
  auto refined = calib::solve_opposition(profile_, glove_, caps_, contacts, run_.geometry,
                                         source_.sensor_count(), source_.bits());
  if (refined.ok()) res = std::move(refined);
  return true;
}

void Walkthrough::save(calib::Calibration& cal) {
  cal.meta.user = run_.user;
  cal.meta.hand = run_.hand;
  cal.meta.glove = source_.glove_id();
  cal.meta.created_utc = tools::utc_now();
  const std::filesystem::path out(run_.out_path);
  std::filesystem::create_directories(out.parent_path().empty() ? std::filesystem::path(".")
                                                                : out.parent_path());
  calib::save_calibration(run_.out_path, cal);
  double worst = 0.0;
  std::size_t worst_i = 0;
  for (std::size_t i = 0; i < hand::kMaxSensors; ++i) {
    if (cal.residual_rad[i] > worst) {
      worst = cal.residual_rad[i];
      worst_i = i;
    }
  }
  char buf[200];
  std::snprintf(buf, sizeof buf,
                "Calibration done in %.0f seconds. Largest fit residual %.1f degrees, %s.",
                session_.elapsed_s(), worst * 180.0 / 3.14159265358979323846,
                glove_.sensors[worst_i].say.c_str());
  // The residual, the time and the path are for the screen; the ear gets the fact that matters
  // to it, that the calibration is done and kept.
  session_.say(buf, "Calibration saved.");
  session_.log_end();
  prompter_.line("Saved to " + run_.out_path);
  const std::string link = source_.link_report();
  if (!link.empty()) prompter_.line(link);
}

int Walkthrough::hand_off(const calib::Calibration& cal) {
  const auto h = daemon_->hand_off(calib::format_calibration(cal), 5.0);
  if (!h.replied) {
    tell("hapticd did not answer " + h.command +
         " within 5 seconds; the file is saved: " + run_.out_path);
    return kExitHandOff;
  }
  if (!h.ok) {
    tell("hapticd refused the new calibration: " + h.message);
    return kExitHandOff;
  }
  tell("hapticd switched to the new calibration: " + h.message);
  return kExitOk;
}

void Walkthrough::tell(const std::string& line) {
  prompter_.line(line);
  voice_.say(line, session_.now_ns());
  voice_.finish();
}

}  // namespace hapticd::calibrate
