// A simulated user guided along the demo tour: the simulated CyberForce (drivers_sim) moves the
// wrist as an admittance (arm mass and damping, the user's hand as a spring toward a scripted
// intent, the commanded force), so the guidance force changes where the hand goes. The user's
// intent follows the tour at walking pace for a hand (5 cm/s) but wanders off it (three sines
// of 3.5 cm across it: up to 5 cm off, often 2-4 cm); the controller, with the shipped force
// settings and device profiles, renders the guidance. With guidance on the hand stays within the 2
// cm corridor; with it off the same user leaves it.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "hapticd/drivers/profiles.hpp"
#include "hapticd/drivers/sim/force_sim.hpp"
#include "hapticd/force_control/controller.hpp"
#include "hapticd/force_control/guidance.hpp"
#include "hapticd/force_control/profiles.hpp"
#include "hapticd/force_control/settings.hpp"

namespace hapticd::force {
namespace {

constexpr std::uint64_t kPeriodNs = 1'000'000;
/// The index fingertip, from the wrist (palm down, fingers along +y, as the demo motion holds it).
const Eigen::Vector3d kIndexFromWrist(0.0, 0.15, -0.05);
constexpr double kIntentSpeed_m_s = 0.05;
constexpr double kWander_m = 0.035;  ///< per axis: up to 5 cm off the path

struct UserRun {
  double inside_fraction = 0.0;
  double mean_distance_m = 0.0;
  double max_distance_m = 0.0;
  double max_force_n = 0.0;
  double max_step_n = 0.0;
};

/// The user's intent for the index fingertip at time t: along the path, off it by the wander
/// (three incommensurate sines from `seed`'s phases, the along-path part removed).
Eigen::Vector3d intent(const GuidePath& path, double t, const std::array<double, 3>& phase) {
  const double s = std::min(kIntentSpeed_m_s * t, path.length_m());
  const auto& segs = path.segments();
  std::size_t i = 0;
  while (i + 1 < segs.size() && segs[i + 1].arc_m <= s)
    ++i;
  const GuideSegment& g = segs[i];
  const Eigen::Vector3d on = g.start_m + std::min(s - g.arc_m, g.length_m) * g.direction;
  Eigen::Vector3d w(std::sin(0.9 * t + phase[0]), std::sin(1.3 * t + phase[1]),
                    std::sin(0.7 * t + phase[2]));
  w -= w.dot(g.direction) * g.direction;
  return on + kWander_m * w;
}

UserRun run_user(bool guided, std::uint32_t seed) {
  const Settings settings = load_settings(HAPTICD_CONFIG_DIR "/force_control.ini");
  drivers::ForceDeviceProfile wrist_profile =
      drivers::load_force_device_profile(HAPTICD_CONFIG_DIR "/devices/cyberforce.ini");
  const drivers::ForceDeviceProfile grasp =
      drivers::load_force_device_profile(HAPTICD_CONFIG_DIR "/devices/cybergrasp.ini");
  // A relaxed user, letting the arm lead: a light grip on the intent.
  wrist_profile.sim_hand_stiffness_n_per_m = 60.0;
  const GuidePath path = load_guide_path(HAPTICD_CONFIG_DIR "/paths/demo-tour.csv");
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 6.28);
  const std::array<double, 3> phase{u(rng), u(rng), u(rng)};

  std::uint64_t now_ns = 1'000'000'000;
  const std::uint64_t start_ns = now_ns;
  sim::SimCyberForce arm(
      wrist_profile,
      [&](double t) -> Eigen::Vector3d { return intent(path, t, phase) - kIndexFromWrist; },
      [&] { return now_ns; });
  EXPECT_EQ(arm.configure(), drivers::Status::kOk);
  EXPECT_EQ(arm.activate(), drivers::Status::kOk);

  ForceController ctl(limits_from_profiles(wrist_profile, grasp, settings), settings, 1000.0);
  GuideSettings gs;
  gs.stiffness_n_per_m = 400.0;
  gs.pull_n = 0.3;
  const Guidance guidance{path, gs, true, false};
  if (guided) ctl.set_guidance(&guidance);
  (void)ctl.enable();

  ForceInput in;
  for (auto& f : in.fingertips)
    f.tendon_direction = Eigen::Vector3d::UnitZ();
  ForceCommand out;
  UserRun r;
  std::size_t counted = 0;
  std::size_t inside = 0;
  double prev_n = 0.0;
  const double duration_s = path.length_m() / kIntentSpeed_m_s;
  for (std::uint64_t tick = 0; static_cast<double>(tick) * 1e-3 < duration_s; ++tick) {
    now_ns += kPeriodNs;
    drivers::WristState ws;
    EXPECT_EQ(arm.read(ws), drivers::Status::kOk);
    const Eigen::Vector3d index = ws.position_m + kIndexFromWrist;
    for (auto& f : in.fingertips) {
      f.tracked_m = f.proxy_m = index;
      f.tracked_velocity_m_s = ws.velocity_m_s;
    }
    in.wrist_velocity_m_s = ws.velocity_m_s;
    in.now_ns = in.glove_time_ns = in.wrist_time_ns = now_ns;
    (void)ctl.step(in, out);
    EXPECT_EQ(ctl.diagnostics().fault, FaultReason::kNone);
    EXPECT_EQ(arm.write(out.wrist_force_n), drivers::Status::kOk);
    const double f = out.wrist_force_n.norm();
    r.max_force_n = std::max(r.max_force_n, f);
    r.max_step_n = std::max(r.max_step_n, std::abs(f - prev_n));
    prev_n = f;
    // After the first 2 s (the forces' ramp, the hand settling from its start).
    if (now_ns - start_ns < 2'000'000'000) continue;
    const double d = path.nearest(index).distance_m;
    ++counted;
    inside += d <= path.corridor_radius_m() ? 1 : 0;
    r.mean_distance_m += d;
    r.max_distance_m = std::max(r.max_distance_m, d);
  }
  r.inside_fraction = static_cast<double>(inside) / static_cast<double>(counted);
  r.mean_distance_m /= static_cast<double>(counted);
  return r;
}

TEST(GuidedUser, AWanderingUserStaysInTheCorridorWithGuidanceAndLeavesItWithout) {
  for (std::uint32_t seed : {1U, 2U, 3U}) {
    const UserRun on = run_user(true, seed);
    const UserRun off = run_user(false, seed);
    std::printf(
        "seed %u: guided inside %.3f mean %.1f mm max %.1f mm (force max %.2f N, step "
        "%.3f N); unguided inside %.3f mean %.1f mm max %.1f mm\n",
        seed, on.inside_fraction, on.mean_distance_m * 1e3, on.max_distance_m * 1e3, on.max_force_n,
        on.max_step_n, off.inside_fraction, off.mean_distance_m * 1e3, off.max_distance_m * 1e3);
    // Measured (seeds 1-3): guided 96-100 % inside, mean 12-13 mm, max 17-24 mm; unguided
    // 17-33 % inside, mean 28-34 mm, max 51-55 mm. Deterministic (a manual clock).
    EXPECT_GE(on.inside_fraction, 0.9) << seed;
    EXPECT_LT(on.mean_distance_m, 0.75 * 0.020) << seed;
    EXPECT_LT(on.max_distance_m, 1.5 * 0.020) << seed;
    EXPECT_LT(off.inside_fraction, 0.5) << seed;
    EXPECT_GT(off.mean_distance_m, 0.020) << seed;
    EXPECT_GT(off.max_distance_m, 2.0 * 0.020) << seed;
    EXPECT_LT(on.mean_distance_m, 0.6 * off.mean_distance_m) << seed;
    // Within the device and rate limits throughout.
    EXPECT_LE(on.max_force_n, 8.8 + 1e-9);
    EXPECT_LE(on.max_step_n, 2.0 + 1e-9);
    EXPECT_EQ(off.max_force_n, 0.0);
  }
}

}  // namespace
}  // namespace hapticd::force
