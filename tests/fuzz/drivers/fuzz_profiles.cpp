// libFuzzer target: the small strict INI loaders of config/ that a user may edit: glove profiles
// (calibration's and the driver's), pose profiles, force-device profiles and scripted wrist
// motions. The first input byte picks the loader, the rest is the file. Each input either loads
// into a value that keeps the loader's documented promises or throws std::runtime_error; no
// crash, no other exception, no hang.
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <stdexcept>
#include <string>

#include "hapticd/calibration/profiles.hpp"
#include "hapticd/drivers/profiles.hpp"
#include "hapticd/drivers/sim/force_sim.hpp"

namespace {

// The loaders read files: each input goes to one scratch file, removed at exit.
struct Scratch {
  std::string path = "/tmp/hapticd_fuzz_profiles_" + std::to_string(::getpid()) + ".ini";
  ~Scratch() { ::unlink(path.c_str()); }
};

const std::string& scratch_path() {
  static const Scratch s;
  return s.path;
}

void check_force_profile(const hapticd::drivers::ForceDeviceProfile& p) {
  if (!(p.max_force_n > 0.0) || !std::isfinite(p.max_force_n)) std::abort();
  if (!(p.continuous_force_n >= 0.0) || p.continuous_force_n > p.max_force_n) std::abort();
  if (p.channels != 1 && p.channels != 5) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  {
    std::ofstream out(scratch_path(), std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data + 1), static_cast<std::streamsize>(size - 1));
  }
  try {
    switch (data[0] % 5) {
      case 0:
        (void)hapticd::calib::load_glove_profile(scratch_path());
        break;
      case 1: {
        const auto poses = hapticd::calib::load_pose_profile(scratch_path());
        for (const auto& pose : poses.poses)
          for (const auto& t : pose.targets)
            if (!std::isfinite(t.angle_rad) || !std::isfinite(t.sd_rad)) std::abort();
        break;
      }
      case 2:
        (void)hapticd::drivers::load_glove_profile(scratch_path());
        break;
      case 3:
        check_force_profile(hapticd::drivers::load_force_device_profile(scratch_path()));
        break;
      default: {
        static const auto wrist = hapticd::drivers::load_force_device_profile(
            HAPTICD_CONFIG_DIR "/devices/cyberforce.ini");
        const auto motion = hapticd::sim::load_wrist_motion(scratch_path(), wrist);
        // Documented: at least two waypoints, the first at 0 s, times strictly increasing.
        if (motion.waypoints.size() < 2 || motion.waypoints.front().t_s != 0.0) std::abort();
        for (std::size_t i = 1; i < motion.waypoints.size(); ++i)
          if (!(motion.waypoints[i].t_s > motion.waypoints[i - 1].t_s)) std::abort();
        if (!motion.orientation.coeffs().allFinite()) std::abort();
        break;
      }
    }
  } catch (const std::runtime_error&) {
  }
  return 0;
}
