// Waiting on a DDS reader in the whole-daemon tests.
#pragma once

#include <chrono>
#include <optional>

#include "hapticd/daemon/dds/entity.hpp"

namespace hapticd::test {

/// The newest sample of `reader` that satisfies `pred`, waiting up to `timeout` for one.
template <typename Msg, typename Pred>
std::optional<Msg> newest_matching(daemon::dds::Reader<Msg>& reader, Pred pred,
                                   std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (!reader.wait(std::chrono::milliseconds(50))) continue;
    std::optional<Msg> last;
    reader.take([&](const Msg& m, const dds_sample_info_t&) { last = m; });
    if (last && pred(*last)) return last;
  }
  return std::nullopt;
}

}  // namespace hapticd::test
