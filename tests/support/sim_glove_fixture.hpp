// The simulated glove the whole-daemon tests run hapticd against (config/hapticd-sim.ini): a
// 22-sensor glove on a pseudo-terminal, its simulated user curling and opening the fingers at
// random, and the truth calibration of that glove in a file.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/drivers/sim/glove_sim.hpp"
#include "hapticd/drivers/sim/motion.hpp"

namespace hapticd::test {

struct SimGloveForDaemon {
  /// Serves the glove on `dir`/glove and writes `dir`/calibration.ini (seeded by `seed`). The
  /// simulated user's fingers follow `motion` (default: curling and opening at random).
  SimGloveForDaemon(const std::filesystem::path& dir, std::uint64_t seed,
                    std::shared_ptr<const sim::MotionSource> motion = nullptr)
      : link((dir / "glove").string()), calibration((dir / "calibration.ini").string()) {
    sim::GloveSimConfig gc;
    gc.realtime_priority = 60;  // streams like hardware on a loaded machine
    gc.sensor_count = 22;
    gc.seed = seed;
    if (!motion) motion = std::make_shared<sim::RandomMotion>(seed);
    server = std::make_unique<sim::SimGloveServer>(gc, std::move(motion));
    server->serve_pty(link);
    calib::save_calibration(
        calibration, sim::truth_calibration(sim::GloveSensorModel::random_glove(seed, 22, 8)));
  }

  /// hapticd's arguments for config/hapticd-sim.ini on this glove, with `scene` and `domain`.
  [[nodiscard]] std::vector<std::string> daemon_args(const std::string& scene,
                                                     std::uint32_t domain) const {
    return {"--config", HAPTICD_CONFIG_DIR "/hapticd-sim.ini",    "--set", "glove.device=" + link,
            "--set",    "glove.calibration_file=" + calibration,  "--set", "touch.scene=" + scene,
            "--set",    "dds.domain_id=" + std::to_string(domain)};
  }

  std::string link;         ///< glove.device
  std::string calibration;  ///< glove.calibration_file
  std::unique_ptr<sim::SimGloveServer> server;
};

}  // namespace hapticd::test
