#include "processes.hpp"

#include <dirent.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <thread>
#include <vector>

#include "hapticd/common/text.hpp"

namespace hapticd::soak::detail {

std::unique_ptr<tools::ChildProcess> start_daemon(const std::string& exe,
                                                  const std::vector<std::string>& args,
                                                  const std::string& log_path,
                                                  const std::string& cyclone_uri) {
  tools::SpawnOptions o;
  o.env = {"CYCLONEDDS_URI=" + cyclone_uri};
  o.output_path = log_path;
  o.die_with_parent = true;  // the daemon never outlives the soak
  return std::make_unique<tools::ChildProcess>(exe, args, o);
}

ProcessSnapshot snapshot(pid_t pid) {
  ProcessSnapshot s;
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0)
      s.rss_kib = common::parse_uint(line.substr(6, line.find("kB") - 6)).value_or(0);
    if (line.rfind("Threads:", 0) == 0)
      s.threads = static_cast<int>(common::parse_int(line.substr(8)).value_or(0));
  }
  const std::string fd_dir = "/proc/" + std::to_string(pid) + "/fd";
  if (DIR* d = ::opendir(fd_dir.c_str())) {
    while (dirent* e = ::readdir(d)) {
      if (e->d_name[0] != '.') ++s.fds;
    }
    ::closedir(d);
    s.valid = s.rss_kib > 0 && s.threads > 0;
  }
  return s;
}

ProcessSnapshot settled_snapshot(pid_t pid) {
  std::vector<ProcessSnapshot> s;
  for (int i = 0; i < 5; ++i) {
    if (i > 0) std::this_thread::sleep_for(std::chrono::milliseconds(300));
    s.push_back(snapshot(pid));
  }
  return settled(s);
}

}  // namespace hapticd::soak::detail

namespace hapticd::soak {

ProcessSnapshot settled(const std::vector<ProcessSnapshot>& snapshots) {
  if (snapshots.empty()) return {};
  ProcessSnapshot out = snapshots.back();
  for (const ProcessSnapshot& s : snapshots) {
    out.valid = out.valid && s.valid;
    out.fds = std::min(out.fds, s.fds);
    out.threads = std::min(out.threads, s.threads);
  }
  return out;
}

}  // namespace hapticd::soak
