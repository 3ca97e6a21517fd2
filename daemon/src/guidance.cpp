// The `guide` command (docs/EXPLORATION.md, "Guidance"): a guide path loaded and checked here, on
// the control thread, mapped through the scene's view in force, and handed to the servo thread
// whole; the force controller ramps it in (or, for `guide off`, out).
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <thread>

#include "daemon_impl.hpp"
#include "log.hpp"

namespace hapticd::daemon::detail {
namespace {

/// The guidance as the servo thread should see it: the file's path through `view`.
std::unique_ptr<force::Guidance> through_view(const force::Guidance& file,
                                              const collision::SceneView& view, bool continues) {
  auto g = std::make_unique<force::Guidance>(
      force::Guidance{file.path.mapped([&view](const Eigen::Vector3d& p) { return view.apply(p); }),
                      file.settings, file.on, continues});
  return g;
}

}  // namespace

bool Daemon::hand_over_guidance(std::unique_ptr<force::Guidance>& g) {
  for (int i = 0; i < 100 && !servo_->offer_guidance(g); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  if (g) return false;
  for (int i = 0; i < 500 && !servo_->guidance_swap_done(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  servo_->collect_retired();
  return true;
}

dds::CommandResult Daemon::guide(const std::string& path, double stiffness_n_per_m, double pull_n) {
  if (auto refused = refused_with_two_hands("guide")) return *refused;
  if (path.empty()) {  // guide off
    if (guide_file_ == nullptr || !guide_file_->on) {
      return dds::CommandResult::success("guidance is already off");
    }
    auto off = std::make_unique<force::Guidance>(*guide_file_);
    off->on = false;
    std::unique_ptr<force::Guidance> g = through_view(*off, view_, false);
    if (!hand_over_guidance(g)) {
      return dds::CommandResult::failure("guide off: the servo thread did not take it (retry)");
    }
    guide_file_ = std::move(off);
    announcement_ = "guidance off";
    log_line(LogLevel::kNotice, "guide off: guidance ramping out");
    publish_status(status_.stale ? "stale" : "running");
    return dds::CommandResult::success("guidance off (ramping out)");
  }
  const std::string file = std::filesystem::absolute(path).lexically_normal().string();
  std::unique_ptr<force::Guidance> g;
  std::unique_ptr<force::Guidance> in_file;
  try {
    force::GuideSettings s;
    if (stiffness_n_per_m >= 0.0) s.stiffness_n_per_m = stiffness_n_per_m;
    if (pull_n >= 0.0) s.pull_n = pull_n;
    force::validate_guide_settings(s);
    in_file = std::make_unique<force::Guidance>(
        force::Guidance{force::load_guide_path(file), s, true, false});
    g = through_view(*in_file, view_, false);
  } catch (const std::exception& e) {
    log_line(LogLevel::kError, "guide refused, the guidance in force stays: %s", e.what());
    return dds::CommandResult::failure(std::string("guide refused, the guidance in force stays: ") +
                                       e.what());
  }
  if (!hand_over_guidance(g)) {
    return dds::CommandResult::failure("guide " + file +
                                       ": the servo thread did not take it (retry)");
  }
  const force::Guidance& in = *in_file;
  char words[256];
  std::snprintf(words, sizeof words,
                "guidance on along %s: %zu points, %.2f metres, corridor %.1f centimetres, "
                "stiffness %.0f newtons per metre, pull %.1f newtons%s",
                std::filesystem::path(file).stem().c_str(), in.path.points_m().size(),
                in.path.length_m(), in.path.corridor_radius_m() * 100.0,
                in.settings.stiffness_n_per_m, in.settings.pull_n,
                status_.forces_enabled ? "" : " (forces are off: enable them to feel it)");
  guide_file_ = std::move(in_file);
  announcement_ = words;
  log_line(LogLevel::kNotice, "guide: %s", words);
  publish_status(status_.stale ? "stale" : "running");
  return dds::CommandResult::success(words);
}

void Daemon::follow_view_with_guidance() {
  if (guide_file_ == nullptr || !guide_file_->on) return;
  try {
    std::unique_ptr<force::Guidance> g = through_view(*guide_file_, view_, true);
    if (!hand_over_guidance(g)) {
      log_line(LogLevel::kError, "guidance not moved with the new view: the servo did not take it");
    }
  } catch (const std::exception& e) {
    log_line(LogLevel::kError, "guidance not moved with the new view: %s", e.what());
  }
}

}  // namespace hapticd::daemon::detail
