// libFuzzer target: the scene-file parser. Any input either parses into a valid SceneSpec or
// throws SceneError; nothing else (no crash, no other exception, no hang).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "hapticd/collision/scene.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const hapticd::collision::SceneSpec spec =
        hapticd::collision::parse_scene(text, "fuzz.ini", "/nonexistent");
    // What parses must be within the documented limits.
    if (spec.objects.empty() || spec.objects.size() > hapticd::collision::kMaxSceneObjects) {
      std::abort();
    }
    for (const auto& o : spec.objects) {
      if (!(o.stiffness_n_per_m > 0.0) || !(o.scale > 0.0) || o.mesh_path.empty() ||
          !o.pose_in_world.matrix().allFinite() || !std::isfinite(o.damping_n_s_per_m)) {
        std::abort();
      }
    }
  } catch (const hapticd::collision::SceneError&) {
  }
  return 0;
}
