// Wall-clock time for files and reports the tools write.
#pragma once

#include <string>

namespace hapticd::tools {

/// Now as ISO 8601 UTC to the second: "2026-12-17T11:35:02Z".
[[nodiscard]] std::string utc_now();

}  // namespace hapticd::tools
