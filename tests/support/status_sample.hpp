// A hapticd/status sample that a test publishes where hapticd would (a stand-in daemon, a domain
// made to look taken).
#pragma once

#include <string>

#include "hapticd/daemon/dds/topics.hpp"

namespace hapticd::test {

/// The string members of a hapticd/status sample, "" where not given, and the sample pointing at
/// them (DDS must not write a null string member). msg() points into this object: write the
/// sample while it lives (a write copies it).
struct StatusSample {
  std::string state = "running";
  std::string version = "test";
  std::string calibration_file, scene_file, glove_hand, glove_info, glove_version, announcement;

  /// The sample with these strings; every other member zero, for the caller to set.
  [[nodiscard]] daemon::dds::DaemonStatusMsg msg() {
    daemon::dds::DaemonStatusMsg m{};
    m.state = state.data();
    m.version = version.data();
    m.calibration_file = calibration_file.data();
    m.scene_file = scene_file.data();
    m.glove_hand = glove_hand.data();
    m.glove_info = glove_info.data();
    m.glove_version = glove_version.data();
    m.announcement = announcement.data();
    return m;
  }
};

}  // namespace hapticd::test
