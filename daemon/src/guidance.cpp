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

bool Daemon::hand_over_guidance(std::unique_ptr<force::Guidance>& g, std::size_t hand) {
  for (int i = 0; i < 100 && !servo_->offer_guidance(g, hand); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  if (g) return false;
  for (int i = 0; i < 500 && !servo_->guidance_swap_done(hand); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  servo_->collect_retired();
  return true;
}

dds::CommandResult Daemon::guide(const std::string& path, double stiffness_n_per_m, double pull_n,
                                 const std::string& hand) {
  const auto named = hand_named("guide", hand);
  if (const auto* refused = std::get_if<dds::CommandResult>(&named)) return *refused;
  const HandIndex& h = std::get<HandIndex>(named);
  std::unique_ptr<force::Guidance>& guide_file = guide_files_[h.index];
  if (path.empty()) {  // guide off
    if (guide_file == nullptr || !guide_file->on) {
      return dds::CommandResult::success("guidance is already off" + h.words);
    }
    auto off = std::make_unique<force::Guidance>(*guide_file);
    off->on = false;
    std::unique_ptr<force::Guidance> g = through_view(*off, view_, false);
    if (!hand_over_guidance(g, h.index)) {
      return dds::CommandResult::failure("guide off" + h.words +
                                         ": the servo thread did not take it (retry)");
    }
    guide_file = std::move(off);
    announcement_ = "guidance off" + h.words;
    log_line(LogLevel::kNotice, "guide off%s: guidance ramping out", h.words.c_str());
    publish_status(status_.stale ? "stale" : "running");
    return dds::CommandResult::success("guidance off" + h.words + " (ramping out)");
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
  if (!hand_over_guidance(g, h.index)) {
    return dds::CommandResult::failure("guide " + file + h.words +
                                       ": the servo thread did not take it (retry)");
  }
  const force::Guidance& in = *in_file;
  char words[320];
  std::snprintf(words, sizeof words,
                "guidance on along %s%s: %zu points, %.2f metres, corridor %.1f centimetres, "
                "stiffness %.0f newtons per metre, pull %.1f newtons%s",
                std::filesystem::path(file).stem().c_str(), h.words.c_str(),
                in.path.points_m().size(), in.path.length_m(), in.path.corridor_radius_m() * 100.0,
                in.settings.stiffness_n_per_m, in.settings.pull_n,
                status_.forces_enabled ? "" : " (forces are off: enable them to feel it)");
  guide_file = std::move(in_file);
  announcement_ = words;
  log_line(LogLevel::kNotice, "guide: %s", words);
  publish_status(status_.stale ? "stale" : "running");
  return dds::CommandResult::success(words);
}

void Daemon::follow_view_with_guidance() {
  for (std::size_t hand = 0; hand < guide_files_.size(); ++hand) {
    const auto& guide_file = guide_files_[hand];
    if (guide_file == nullptr || !guide_file->on) continue;
    try {
      std::unique_ptr<force::Guidance> g = through_view(*guide_file, view_, true);
      if (!hand_over_guidance(g, hand)) {
        log_line(LogLevel::kError,
                 "guidance not moved with the new view: the servo did not take it");
      }
    } catch (const std::exception& e) {
      log_line(LogLevel::kError, "guidance not moved with the new view: %s", e.what());
    }
  }
}

}  // namespace hapticd::daemon::detail
