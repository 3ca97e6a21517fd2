// Runs a built tool (HAPTICD_BIN_DIR) as a child process and captures its output.
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <utility>
#include <vector>

#include "hapticd/tools/run_command.hpp"

namespace hapticd::daemon::dds::test {

using ToolResult = ::hapticd::tools::ToolResult;
using ::hapticd::tools::run_command;

/// Runs the built tool `tool` (HAPTICD_BIN_DIR) with `args` (run_command).
inline ToolResult run_tool(const std::string& tool, const std::vector<std::string>& args,
                           std::chrono::milliseconds timeout = std::chrono::seconds(20)) {
  std::vector<std::string> all{std::string(HAPTICD_BIN_DIR) + "/" + tool};
  all.insert(all.end(), args.begin(), args.end());
  return run_command(std::move(all), timeout);
}

}  // namespace hapticd::daemon::dds::test
