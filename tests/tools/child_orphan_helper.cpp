// child_process_test's parent to be killed: starts `sh`, which starts a background `sleep` (the
// grandchild) and replaces itself with another (the child), through tests/support's ChildProcess,
// writes both pids to files in the folder given, and waits to be killed.
//   child_orphan_helper DIR    writes DIR/child and DIR/grandchild (each a pid, renamed in whole)
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "daemon_process.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: child_orphan_helper DIR\n");
    return 2;
  }
  const std::string dir = argv[1];
  const std::string script = "sleep 300 & echo $! >'" + dir + "/grandchild.tmp' && mv '" + dir +
                             "/grandchild.tmp' '" + dir + "/grandchild' && exec sleep 300";
  hapticd::test::ChildProcess child("/bin/sh", {"-c", script}, {}, dir + "/sh.out");
  { std::ofstream(dir + "/child.tmp") << child.pid() << '\n'; }
  if (std::rename((dir + "/child.tmp").c_str(), (dir + "/child").c_str()) != 0) return 1;
  for (;;)
    ::pause();
}
