// libFuzzer target: the daemon's configuration parser. Any text either parses into a
// configuration whose values are inside their documented ranges or throws ConfigError (whose
// message names the file); nothing else: no crash, no other exception, no hang.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "hapticd/daemon/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const auto cfg = hapticd::daemon::parse_config(text, "fuzz.ini", "/nonexistent");
    const auto& l = cfg.loop;
    if (!std::isfinite(l.rate_hz) || l.rate_hz < 100.0 || l.rate_hz > 10000.0) std::abort();
    if (cfg.realtime.servo_priority < 0 || cfg.realtime.servo_priority > 99) std::abort();
    if (cfg.realtime.acquisition_priority < 0 || cfg.realtime.acquisition_priority > 99)
      std::abort();
    if (cfg.realtime.publisher_priority < 0 || cfg.realtime.publisher_priority > 99) std::abort();
    if (cfg.dds.domain_id > 232) std::abort();
    // Paths come out absolute (resolved against the configuration's folder), or empty.
    for (const std::string* path :
         {&cfg.force.settings_file, &cfg.touch.scene, &cfg.dds.config_file})
      if (!path->empty() && path->front() != '/') std::abort();
    if (!std::isfinite(cfg.hand.length_m) || !(cfg.hand.length_m > 0.0)) std::abort();
    if (!std::isfinite(cfg.hand.breadth_m) || !(cfg.hand.breadth_m > 0.0)) std::abort();
  } catch (const hapticd::daemon::ConfigError& e) {
    if (std::string_view(e.what()).find("fuzz.ini") == std::string_view::npos) std::abort();
  }
  return 0;
}
