// Helpers shared by the hand_model tests.
#pragma once

#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <string>

#include "hapticd/hand_model/constraints.hpp"

namespace hapticd::hand::test {

inline std::string shipped_constraints_path() {
  return std::string(HAPTICD_CONFIG_DIR) + "/hand/constraints.ini";
}

constexpr double kDeg = std::numbers::pi / 180.0;

inline double& at(SensorAngles& s, Sensor k) {
  return s[static_cast<std::size_t>(k)];
}

/// Random sensor angles: half uniform in a box well beyond the ranges, half near a boundary
/// (the rest pose or a corner, plus a small perturbation), where the projection is hardest.
inline SensorAngles random_input(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> wide(-60.0 * kDeg, 160.0 * kDeg);
  std::uniform_real_distribution<double> small(-3.0 * kDeg, 3.0 * kDeg);
  std::bernoulli_distribution coin(0.5);
  SensorAngles s;
  if (coin(rng)) {
    for (double& v : s)
      v = wide(rng);
  } else {
    std::uniform_int_distribution<int> corner(0, 2);
    for (double& v : s) {
      const int c = corner(rng);
      v = (c == 0 ? 0.0 : c == 1 ? 15.0 * kDeg : 90.0 * kDeg) + small(rng);
    }
  }
  return s;
}

/// A random input (random_input) and what `proj` made of it.
struct Projected {
  SensorAngles in{};
  SensorAngles out{};
  ProjectionReport rep;
};

inline Projected project_random(const Projector& proj, std::mt19937_64& rng) {
  Projected p;
  p.in = random_input(rng);
  proj.project(p.in, p.out, p.rep);
  return p;
}

}  // namespace hapticd::hand::test
