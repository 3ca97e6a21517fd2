// The daemon's DDS commands (dds::CommandHandler), answered on the control thread.
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <thread>

#include "daemon_impl.hpp"
#include "hapticd/calibration/calibration_file.hpp"
#include "log.hpp"

namespace hapticd::daemon::detail {
namespace {

/// A calibration command refused: logged, and the reply says the calibration in force stays.
dds::CommandResult calibration_refused(const char* command, const std::exception& e) {
  log_line(LogLevel::kError, "%s refused, the calibration in force stays: %s", command, e.what());
  return dds::CommandResult::failure(std::string("calibration in force stays: ") + e.what());
}

}  // namespace

void Daemon::apply_calibration(const GloveConfig& glove, std::size_t hand) {
  const ModuleSet& m = hand == 0 || !modules_.other ? modules_ : *modules_.other;
  std::unique_ptr<SensorStage> stage = build_sensor_stage(glove, m.glove_sensor_count);
  // The servo thread takes it between two ticks; wait (bounded) for a previous swap.
  for (int i = 0; i < 100 && !servo_->offer_sensor_stage(stage, hand); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  if (stage) throw std::runtime_error("the servo thread did not take the new calibration");
  calibrated_ = true;
  log_line(LogLevel::kNotice, "calibration %s handed to the servo thread",
           glove.calibration_file.c_str());
}

std::variant<Daemon::HandIndex, dds::CommandResult> Daemon::hand_named(
    const char* command, const std::string& hand) const {
  const std::string given = hand.empty() ? std::string("none") : "'" + hand + "'";
  if (cfg_.hands.empty()) {
    const std::string_view side = hand::side_name(cfg_.glove.side);
    if (hand.empty() || hand == side) return HandIndex{};
    return dds::CommandResult::failure(std::string(command) + ": hand " + given +
                                       ": this daemon has one hand, the " + std::string(side) +
                                       " (glove.side)");
  }
  for (std::size_t i = 0; i < cfg_.hands.size(); ++i) {
    const std::string_view side = hand::side_name(cfg_.hands[i].side);
    if (hand == side) return HandIndex{i, " (" + hand + " hand)"};
  }
  return dds::CommandResult::failure(std::string(command) + ": hand " + given +
                                     ": this daemon has two hands, name the one it acts on "
                                     "(left or right; hapticd-ctl --hand)");
}

dds::CommandResult Daemon::status() {
  const auto& st = servo_->stats();
  // Read afresh (a connect may be newer than the last status published); glove_id_, which
  // decides when hapticd/status is republished, is the diagnostics' to update.
  const GloveIdentity id = acquisition_ ? acquisition_->identity() : GloveIdentity{};
  nlohmann::ordered_json reply;
  reply["state"] = status_.stale ? "stale" : "running";
  reply["stale"] = status_.stale;
  reply["calibrated"] = status_.calibrated;
  reply["calibration_file"] = cfg_.glove.calibration_file;
  reply["forces_enabled"] = status_.forces_enabled;
  reply["force_fault"] = status_.force_fault;
  reply["glove"] = health_name(status_.glove);
  reply["side"] = hand::side_name(cfg_.glove.side);  // glove.side: the hand it is bound to
  reply["glove_hand"] = id.hand;
  reply["glove_info"] = id.info;
  reply["glove_version"] = id.version;
  reply["glove_records"] = status_.glove_records;
  reply["ticks"] = st.ticks.load();
  reply["overruns"] = st.overruns.load();
  reply["wakeup_p99_us"] = std::round(st.wakeup_latency.quantile_ns(0.99) * 1e-2) / 10.0;
  reply["rt"] = grant_.describe();
  if (modules_.scene) {
    nlohmann::ordered_json detail = nlohmann::ordered_json::object();
    for (std::size_t i = 0; i < modules_.scene->objects.size(); ++i) {
      const auto& o = modules_.scene->objects[i];
      detail[o.spec.name] = {{"level", view_.level(i)}, {"levels", o.level_count()}};
    }
    reply["detail"] = detail;
    reply["scale"] = view_.scale;
  }
  // The first hand's (with two hands, the right's).
  const auto& guide_file = guide_files_[0];
  nlohmann::ordered_json guidance = {{"on", guide_file != nullptr && guide_file->on}};
  if (guide_file != nullptr) {
    guidance["path"] = guide_file->path.source();
    guidance["stiffness_n_per_m"] = guide_file->settings.stiffness_n_per_m;
    guidance["pull_n"] = guide_file->settings.pull_n;
    guidance["corridor_radius_m"] = guide_file->path.corridor_radius_m();
  }
  guidance["ramp"] = status_.guide_ramp;
  guidance["distance_m"] = status_.guide_distance_m;
  guidance["inside"] = status_.guide_inside;
  guidance["arc_m"] = status_.guide_arc_m;
  guidance["length_m"] = status_.guide_length_m;
  reply["guidance"] = guidance;
  reply["announcement"] = announcement_;
  if (recorder_) {
    reply["recording"] = {{"state", recorder_->state()},
                          {"bag", recorder_->current_bag()},
                          {"bags", recorder_->bags()},
                          {"messages", recorder_->messages()}};
  }
  // A glove's info string is raw bytes: invalid UTF-8 is replaced, never a throw.
  return dds::CommandResult::success(
      reply.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
}

dds::CommandResult Daemon::put_in_force(const GloveConfig& glove, const HandIndex& hand,
                                        const char* command) {
  try {
    apply_calibration(glove, hand.index);
  } catch (const std::exception& e) {
    return calibration_refused(command, e);
  }
  // With two hands cfg_.glove is the first hand's too (with_first_hand): both stay one.
  if (hand.index == 0) cfg_.glove.calibration_file = glove.calibration_file;
  if (!cfg_.hands.empty()) cfg_.hands[hand.index].glove.calibration_file = glove.calibration_file;
  return dds::CommandResult::success("calibration in force" + hand.words + ": " +
                                     glove.calibration_file);
}

dds::CommandResult Daemon::reload_calibration() {
  if (cfg_.glove.transport == GloveTransport::kNone) {
    return dds::CommandResult::failure("no glove configured");
  }
  try {
    apply_calibration(cfg_.glove);
    if (!cfg_.hands.empty()) apply_calibration(cfg_.hands[1].glove, 1);
  } catch (const std::exception& e) {
    return calibration_refused("reload_calibration", e);
  }
  if (!cfg_.hands.empty()) {
    return dds::CommandResult::success("calibrations reloaded: " + cfg_.glove.calibration_file +
                                       ", " + cfg_.hands[1].glove.calibration_file);
  }
  return dds::CommandResult::success("calibration reloaded: " + cfg_.glove.calibration_file);
}

dds::CommandResult Daemon::set_calibration_file(const std::string& path, const std::string& hand) {
  const auto named = hand_named("set_calibration_file", hand);
  if (const auto* refused = std::get_if<dds::CommandResult>(&named)) return *refused;
  const HandIndex& h = std::get<HandIndex>(named);
  if (glove_of(h.index).transport == GloveTransport::kNone) {
    return dds::CommandResult::failure("no glove configured");
  }
  GloveConfig g = glove_of(h.index);
  g.calibration_file = std::filesystem::absolute(path).lexically_normal().string();
  return put_in_force(g, h, "set_calibration_file");
}

dds::CommandResult Daemon::set_calibration(const std::string& text, const std::string& hand) {
  const auto named = hand_named("set_calibration", hand);
  if (const auto* refused = std::get_if<dds::CommandResult>(&named)) return *refused;
  const HandIndex& h = std::get<HandIndex>(named);
  const ModuleSet& m = h.index == 0 ? modules_ : *modules_.other;
  if (glove_of(h.index).transport == GloveTransport::kNone) {
    return dds::CommandResult::failure("no glove configured");
  }
  GloveConfig g = glove_of(h.index);
  try {
    // All of it checked before anything is written: a refused calibration changes nothing.
    const calib::Calibration cal = calib::parse_calibration(text, "set_calibration");
    // The user's name becomes a file name: letters, digits, '_', '.', '-', not a leading '.'.
    const std::string& user = cal.meta.user;
    const bool plain = std::all_of(user.begin(), user.end(), [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '.' || c == '-';
    });
    if (user.empty() || user.size() > 64 || user.front() == '.' || !plain) {
      throw std::runtime_error("set_calibration: key 'calibration.user' = '" + user +
                               "': 1..64 of A-Z a-z 0-9 _ . - (not starting with '.')");
    }
    if (m.glove_sensor_count != 0 && cal.sensor_count != m.glove_sensor_count) {
      throw std::runtime_error("set_calibration: a calibration for " +
                               std::to_string(cal.sensor_count) + " sensors, the" + h.words +
                               " glove has " + std::to_string(m.glove_sensor_count));
    }
    check_calibration_side(cal, g, "set_calibration");
    g.calibration_file =
        (std::filesystem::path(g.calibration_dir) / (user + "-" + cal.meta.hand + ".ini")).string();
    std::filesystem::create_directories(g.calibration_dir);
    calib::write_file_atomically(g.calibration_file, text);
  } catch (const std::exception& e) {
    return calibration_refused("set_calibration", e);
  }
  return put_in_force(g, h, "set_calibration");
}

dds::CommandResult Daemon::load_scene(const std::string& path) {
  const std::string file = std::filesystem::absolute(path).lexically_normal().string();
  TouchStages stage;
  SharedScene loaded;
  try {
    // Loads the meshes and builds the touch world here, on the control thread.
    // The import may take up to touch.mesh_import_timeout_s per mesh: meanwhile keep feeding the
    // systemd watchdog (WatchdogSec is far shorter) while the servo loop ticks, drain its log, and
    // give up at SIGTERM (systemd's stop timeout, and the user, would not wait for the import).
    loaded = load_touch_scene(file, cfg_.touch, [this] { return keep_alive(); });
    stage = build_touch_stages(loaded, {});
  } catch (const std::exception& e) {
    log_line(LogLevel::kError, "load_scene refused, the scene in force stays: %s", e.what());
    return dds::CommandResult::failure(std::string("scene in force stays (") +
                                       (scene_in_force_.empty() ? "none" : scene_in_force_) +
                                       "): " + e.what());
  }
  // Described here, on the control thread (the scene is immutable and shared with the stage).
  // Decimating a large mesh takes several passes over it: the watchdog is fed in between.
  const dds::SceneDescription view =
      describe_scene(loaded.get(), file, kSceneTriangleBudget, [this] { (void)keep_alive(); });
  SharedScene scene = std::move(loaded);
  if (!hand_over_touch(stage)) {
    return dds::CommandResult::failure("scene in force stays: the servo thread did not take " +
                                       file + " (a previous swap is pending)");
  }
  modules_.scene = std::move(scene);
  if (modules_.other) modules_.other->scene = modules_.scene;
  view_ = {};
  scene_in_force_ = file;  // touch.scene in the file stays what a restart loads
  announcement_ = "scene " + modules_.scene->name + " loaded, full detail, scale 1";
  log_line(LogLevel::kNotice, "scene %s handed to the servo thread", file.c_str());
  publish_status(status_.stale ? "stale" : "running");
  publish_scene(view);
  follow_view_with_guidance();  // the guide path in the new scene's (unscaled) view
  return dds::CommandResult::success("scene in force: " + file +
                                     (status_.forces_enabled ? " (forces re-arming)" : ""));
}

Daemon::TouchStages Daemon::build_touch_stages(const SharedScene& scene,
                                               const collision::SceneView& view) const {
  if (modules_.other) return build_touch_stages_two_hands(scene, view);
  TouchStages stages;
  stages[0] = build_touch_stage(scene, view);
  return stages;
}

bool Daemon::hand_over_touch(TouchStages& stages) {
  const std::size_t hands = modules_.other ? 2 : 1;
  // The servo thread takes each between two ticks; wait (bounded) for a previous swap.
  bool offered = true;
  for (std::size_t h = 0; h < hands; ++h) {
    for (int i = 0; i < 100 && !servo_->offer_touch_stage(stages[h], h); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    if (stages[h]) {
      log_line(LogLevel::kError, "touch stage of hand %zu not taken (a previous swap is pending)",
               h);
      offered = false;
    }
  }
  for (std::size_t h = 0; h < hands; ++h) {
    for (int i = 0; i < 500 && !servo_->touch_swap_done(h); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  servo_->collect_retired();  // the old worlds, freed here once the servo thread let go of them
  return offered;
}

dds::CommandResult Daemon::show_view(const collision::SceneView& view, const std::string& words,
                                     const char* command) {
  TouchStages stage;
  try {
    stage = build_touch_stages(modules_.scene, view);  // here, on the control thread
  } catch (const std::exception& e) {
    log_line(LogLevel::kError, "%s refused, the view in force stays: %s", command, e.what());
    return dds::CommandResult::failure(std::string(command) + " refused: " + e.what());
  }
  if (!hand_over_touch(stage)) {
    return dds::CommandResult::failure(std::string(command) +
                                       ": the servo thread did not take it (a swap is pending)");
  }
  view_ = view;
  announcement_ = words;
  log_line(LogLevel::kNotice, "%s: %s", command, words.c_str());
  publish_status(status_.stale ? "stale" : "running");
  return dds::CommandResult::success(words);
}

dds::CommandResult Daemon::set_detail(std::uint32_t level, const std::string& object) {
  if (!modules_.scene) return dds::CommandResult::failure("set_detail: no scene loaded");
  const collision::Scene& scene = *modules_.scene;
  collision::SceneView view = view_;
  view.levels.resize(scene.objects.size(), 0);
  std::string words;
  if (object.empty()) {
    // Every object: one with fewer levels shows its coarsest.
    std::size_t clamped = 0;
    for (std::size_t i = 0; i < scene.objects.size(); ++i) {
      const std::size_t top = scene.objects[i].level_count() - 1;
      view.levels[i] = std::min<std::size_t>(level, top);
      clamped += view.levels[i] != level ? 1 : 0;
    }
    words = "level of detail " + std::to_string(level) + (level == 0 ? " (full)" : " (coarser)") +
            " for every object";
    if (clamped != 0) words += ", " + std::to_string(clamped) + " at their coarsest";
  } else {
    const int i = scene.find(object);
    if (i < 0) {
      return dds::CommandResult::failure("set_detail: the scene has no object '" + object + "'");
    }
    const std::size_t count = scene.objects[static_cast<std::size_t>(i)].level_count();
    if (level >= count) {
      return dds::CommandResult::failure("set_detail: object '" + object + "' has levels 0.." +
                                         std::to_string(count - 1) + ", not " +
                                         std::to_string(level));
    }
    view.levels[static_cast<std::size_t>(i)] = level;
    words = "level of detail " + std::to_string(level) + (level == 0 ? " (full)" : " (coarser)") +
            " for " + object;
  }
  return show_view(view, words, "set_detail");
}

dds::CommandResult Daemon::set_scale(double factor) {
  if (!modules_.scene) return dds::CommandResult::failure("set_scale: no scene loaded");
  // About the point the hand explores; without a hand, the middle of the scene as shown.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  if (status_.exploring) {
    centre = {status_.explore_point_m[0], status_.explore_point_m[1], status_.explore_point_m[2]};
  } else {
    Eigen::AlignedBox3d box;
    for (const auto& o : modules_.scene->objects)
      box.extend(o.world_bounds_m);
    centre = view_.apply(box.center());
  }
  collision::SceneView view;
  try {
    view = collision::rescaled(view_, factor, centre);
  } catch (const std::exception& e) {
    return dds::CommandResult::failure(std::string("set_scale refused: ") + e.what());
  }
  char words[160];
  std::snprintf(words, sizeof words, "scene scaled to %.2f times%s", factor,
                status_.exploring ? " around the explored point" : " around its middle");
  dds::CommandResult r = show_view(view, words, "set_scale");
  if (r.ok) follow_view_with_guidance();
  return r;
}

dds::CommandResult Daemon::set_forces_enabled(bool enabled) {
  servo_->request_forces(enabled);
  log_line(LogLevel::kNotice, "forces %s by command", enabled ? "enabled" : "disabled");
  return dds::CommandResult::success(
      enabled ? "forces enabling (ramp in once springs are near zero)" : "forces ramping to zero");
}

dds::CommandResult Daemon::sim_fault(const std::string& device, std::uint32_t ms,
                                     const std::string& hand) {
  const auto named = hand_named("sim_fault", hand);
  if (const auto* refused = std::get_if<dds::CommandResult>(&named)) return *refused;
  const HandIndex& h = std::get<HandIndex>(named);
  const ModuleSet& m = h.index == 0 ? modules_ : *modules_.other;
  const auto& inject = device == "wrist" ? m.wrist_sim_fault : m.fingers_sim_fault;
  if (!inject) {
    return dds::CommandResult::failure("sim_fault " + device + h.words + ": the " + device +
                                       " device's plug-in has no fault hook");
  }
  inject(std::uint64_t{ms} * 1'000'000);
  log_line(LogLevel::kWarning, "sim_fault: simulated %s device fault for %u ms%s", device.c_str(),
           ms, h.words.c_str());
  return dds::CommandResult::success("simulated " + device + " device fault for " +
                                     std::to_string(ms) + " ms" + h.words);
}

}  // namespace hapticd::daemon::detail
