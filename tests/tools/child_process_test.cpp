// tests/support's ChildProcess (tools/common's spawner with die_with_parent and
// own_process_group) leaves nothing running: not when its parent is killed with SIGKILL (no
// destructor runs: the child by PR_SET_PDEATHSIG, the grandchild by the group guard), not when
// it is destroyed, not when the child ends by itself before its grandchild.
#include <gtest/gtest.h>
#include <signal.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "daemon_process.hpp"
#include "hapticd/tools/process.hpp"

namespace hapticd::test {
namespace {

using namespace std::chrono_literals;

/// The start time (field 22 of /proc/PID/stat, clock ticks since boot) of a live process; 0 once
/// it is gone or a zombie (reaped or not: it runs nothing and holds nothing).
unsigned long long start_time(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string text;
  if (!std::getline(in, text)) return 0;
  const auto close = text.rfind(')');  // the command name may hold spaces and parentheses
  if (close == std::string::npos) return 0;
  std::istringstream fields(text.substr(close + 2));
  std::string state;
  fields >> state;
  if (state == "Z" || state == "X") return 0;
  std::string skip;
  for (int i = 4; i < 22; ++i)
    fields >> skip;
  unsigned long long t = 0;
  fields >> t;
  return t;
}

/// The pid in `path` once it exists (waits up to `timeout`, scaled); -1 if it never does.
pid_t read_pid(const std::string& path, std::chrono::milliseconds timeout) {
  pid_t pid = -1;
  (void)eventually([&] { return static_cast<bool>(std::ifstream(path) >> pid); }, timeout);
  return pid;
}

/// A process seen alive once, told apart from a later one that gets the same pid; killed at the
/// end of the test if still alive, so that a failed test leaves nothing behind either.
class Watched {
 public:
  explicit Watched(pid_t pid) : pid_(pid), started_(pid > 0 ? start_time(pid) : 0) {}
  /// The process whose pid the file at `path` holds (waiting for it up to 10 s, scaled).
  explicit Watched(const std::filesystem::path& path) : Watched(read_pid(path.string(), 10s)) {}
  Watched(const Watched&) = delete;
  Watched& operator=(const Watched&) = delete;
  ~Watched() {
    if (alive()) ::kill(pid_, SIGKILL);
  }
  [[nodiscard]] bool alive() const { return started_ != 0 && start_time(pid_) == started_; }

 private:
  pid_t pid_;
  unsigned long long started_;
};

std::string grandchild_script(const TempDir& dir, const std::string& then) {
  return "sleep 300 & echo $! >'" + dir.path().string() + "/gc.tmp' && mv '" + dir.path().string() +
         "/gc.tmp' '" + dir.path().string() + "/gc'" + then;
}

TEST(ChildProcess, ChildAndGrandchildDieWithAParentKilledBySigkill) {
  TempDir dir;
  // The parent is started plainly (no death signal, no group): only the helper's own
  // ChildProcess can take its children down.
  tools::ChildProcess parent(
      HAPTICD_BIN_DIR "/child_orphan_helper", {dir.path().string()},
      tools::SpawnOptions{.env = {}, .output_path = dir.write("parent.out", "")});
  const Watched child(dir.path() / "child");
  const Watched grandchild(dir.path() / "grandchild");
  ASSERT_TRUE(child.alive()) << "no child written";
  ASSERT_TRUE(grandchild.alive()) << "no grandchild written";
  ASSERT_FALSE(parent.poll_exit().has_value());

  parent.signal(SIGKILL);
  ASSERT_EQ(parent.wait_exit(scaled(std::chrono::nanoseconds(10s))), 128 + SIGKILL);
  EXPECT_TRUE(eventually([&] { return !child.alive(); }, 1s)) << "the child outlived its parent";
  EXPECT_TRUE(eventually([&] { return !grandchild.alive(); }, 1s))
      << "the grandchild outlived its grandparent";
}

TEST(ChildProcess, DestroyingItKillsTheGrandchildrenToo) {
  TempDir dir;
  std::optional<Watched> child;
  std::optional<Watched> grandchild;
  {
    ChildProcess c("/bin/sh", {"-c", grandchild_script(dir, " && exec sleep 300")}, {},
                   (dir.path() / "out").string());
    grandchild.emplace(dir.path() / "gc");
    child.emplace(c.pid());
    ASSERT_TRUE(grandchild->alive());
    ASSERT_TRUE(child->alive());
  }
  EXPECT_FALSE(child->alive());  // reaped by the destructor
  EXPECT_TRUE(eventually([&] { return !grandchild->alive(); }, 1s));
}

TEST(ChildProcess, AChildThatEndsTakesItsGrandchildrenWithIt) {
  TempDir dir;
  ChildProcess c("/bin/sh", {"-c", grandchild_script(dir, "")}, {}, (dir.path() / "out").string());
  const Watched grandchild(dir.path() / "gc");
  ASSERT_TRUE(grandchild.alive());
  ASSERT_EQ(c.wait_exit(10s), 0);
  EXPECT_TRUE(eventually([&] { return !grandchild.alive(); }, 1s));
}

TEST(ChildProcess, ThreadsStartChildrenAtOnceWhileOthersAllocate) {
  // fork in a process whose other threads hold malloc's and the sanitizers' locks: the children
  // and the guard (started by whichever thread comes first) run only async-signal-safe code.
  TempDir dir;
  std::atomic<bool> stop{false};
  std::thread busy([&] {
    while (!stop.load()) {
      std::vector<std::string> v(64, std::string(100, 'x'));
      (void)v;
    }
  });
  std::vector<std::thread> starters;
  std::atomic<int> ok{0};
  for (int t = 0; t < 4; ++t) {
    starters.emplace_back([&, t] {
      for (int i = 0; i < 5; ++i) {
        ChildProcess c("/bin/sh", {"-c", "exit 3"}, {},
                       (dir.path() / ("out" + std::to_string(t))).string());
        if (c.wait_exit(10s) == 3) ++ok;
      }
    });
  }
  for (auto& s : starters)
    s.join();
  stop = true;
  busy.join();
  EXPECT_EQ(ok.load(), 20);
}

}  // namespace
}  // namespace hapticd::test
