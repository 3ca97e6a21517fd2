// Runs a program to its end and captures its output: for tools and tests (hapticd-soak's
// namespaces, the tests' built tools).
#pragma once

#include <chrono>
#include <string>
#include <vector>

namespace hapticd::tools {

struct ToolResult {
  int exit_code = -1;  ///< -1: killed after the timeout
  std::string out;
  std::string err;
};

/// Runs `command` (command[0] an executable's path, the rest its arguments) to its end, killed
/// (exit_code -1) after `timeout`; stdout and stderr captured.
ToolResult run_command(std::vector<std::string> all, std::chrono::milliseconds timeout);

}  // namespace hapticd::tools
