#include "hapticd/tools/utc.hpp"

#include <ctime>

#include "hapticd/common/text.hpp"

namespace hapticd::tools {

std::string utc_now() {
  return common::utc_text(std::time(nullptr), common::UtcStyle::kIso8601);
}

}  // namespace hapticd::tools
