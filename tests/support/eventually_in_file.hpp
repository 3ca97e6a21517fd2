// Waiting for a line in a file a child process writes (a daemon's captured stderr, say).
#pragma once

#include <chrono>
#include <filesystem>
#include <string>

#include "daemon_process.hpp"
#include "test_files.hpp"

namespace hapticd::test {

/// True once the file at `path` holds `needle`, read again every few milliseconds until
/// `timeout` (scaled under a sanitizer, as `eventually`) passes; false if it never did.
inline bool eventually_in_file(const std::filesystem::path& path, const std::string& needle,
                               std::chrono::milliseconds timeout) {
  return eventually([&] { return read_file(path).find(needle) != std::string::npos; }, timeout);
}

}  // namespace hapticd::test
