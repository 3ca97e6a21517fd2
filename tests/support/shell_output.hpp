// Runs a shell command line (a built tool with its redirections) and captures its stdout.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <string>

namespace hapticd::test {

struct ShellRun {
  int status = -1;  ///< the exit status; -1 when it did not start or was killed by a signal
  std::string out;
};

inline ShellRun shell_output(const std::string& command) {
  ShellRun r;
  FILE* p = ::popen(command.c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0)
    r.out.append(buf, n);
  const int rc = ::pclose(p);
  r.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  return r;
}

}  // namespace hapticd::test
