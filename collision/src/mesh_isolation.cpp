// load_mesh's isolated import: hapticd-mesh-import in a child process (posix_spawn, no shell),
// its stdout and stderr read with poll() against a wall-clock deadline, the child killed and
// reaped on timeout or on any error here, and its reply decoded and checked again in this process.
#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <sstream>
#include <thread>
#include <vector>

#include "hapticd/common/unique_fd.hpp"
#include "mesh_import.hpp"

extern char** environ;  // NOLINT: POSIX

namespace hapticd::collision {
namespace detail {
namespace {

using Clock = std::chrono::steady_clock;
using common::UniqueFd;

constexpr std::size_t kMaxStderrBytes = 16 * 1024;
constexpr unsigned kWaitSliceMs = 100;  // MeshLimits::on_wait at least this often

std::string format_seconds(double s) {
  std::ostringstream os;
  os << s;
  return os.str();
}

std::string format_double(double v) {
  std::array<char, 64> buf{};
  std::snprintf(buf.data(), buf.size(), "%.17g", v);
  return buf.data();
}

/// Owns a child process: kills (SIGKILL) and reaps it unless it was reaped already.
struct Child {
  pid_t pid = -1;
  Child() = default;
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  ~Child() { kill_and_reap(); }
  void kill_and_reap() noexcept {
    if (pid <= 0) return;
    ::kill(pid, SIGKILL);
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    pid = -1;
  }
};

struct SpawnAttr {
  posix_spawnattr_t attr{};
  posix_spawn_file_actions_t actions{};
  SpawnAttr() {
    posix_spawnattr_init(&attr);
    posix_spawn_file_actions_init(&actions);
  }
  SpawnAttr(const SpawnAttr&) = delete;
  SpawnAttr& operator=(const SpawnAttr&) = delete;
  ~SpawnAttr() {
    posix_spawn_file_actions_destroy(&actions);
    posix_spawnattr_destroy(&attr);
  }
};

void make_pipe(const std::filesystem::path& path, UniqueFd& read_end, UniqueFd& write_end) {
  int p[2];
  if (::pipe2(p, O_CLOEXEC) != 0) {
    mesh_fail(path,
              std::string("cannot create a pipe for the mesh importer: ") + std::strerror(errno));
  }
  read_end.reset(p[0]);
  write_end.reset(p[1]);
  // Only our end: the child's end stays blocking.
  ::fcntl(read_end.get(), F_SETFL, ::fcntl(read_end.get(), F_GETFL) | O_NONBLOCK);
}

std::string trimmed(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' '))
    s.pop_back();
  return s;
}

template <typename T>
T take(std::string_view bytes, std::size_t& at) {
  T v{};
  std::memcpy(&v, bytes.data() + at, sizeof(T));
  at += sizeof(T);
  return v;
}

}  // namespace

std::string encode_reply(const Mesh& mesh) {
  const std::uint64_t nv = mesh.vertices_m.size();
  const std::uint64_t nt = mesh.triangles.size();
  const std::uint64_t dropped = mesh.dropped_degenerate;
  std::string out;
  out.reserve(kReplyHeaderBytes + nv * 24 + nt * 12);
  auto put = [&out](const void* p, std::size_t n) { out.append(static_cast<const char*>(p), n); };
  out.append(kReplyMagic);
  const std::uint32_t version = kReplyVersion, zero = 0;
  put(&version, 4);
  put(&zero, 4);
  put(&nv, 8);
  put(&nt, 8);
  put(&dropped, 8);
  for (const auto& v : mesh.vertices_m) {
    const double xyz[3] = {v.x(), v.y(), v.z()};
    put(xyz, sizeof xyz);
  }
  for (const auto& t : mesh.triangles)
    put(t.data(), 12);
  return out;
}

std::uintmax_t max_reply_bytes(const MeshLimits& limits) noexcept {
  const std::uintmax_t t = limits.max_triangles;
  return kReplyHeaderBytes + (3 * t + 3) * 24 + t * 12;
}

Mesh decode_reply(const std::filesystem::path& path, std::string_view bytes,
                  const MeshLimits& limits) {
  auto bad = [&path](const std::string& why) {
    mesh_fail(path, "mesh importer sent a malformed reply (" + why + ")");
  };
  if (bytes.size() < kReplyHeaderBytes) {
    bad(std::to_string(bytes.size()) + " bytes, shorter than the " +
        std::to_string(kReplyHeaderBytes) + "-byte header");
  }
  if (bytes.substr(0, kReplyMagic.size()) != kReplyMagic) bad("bad magic");
  std::size_t at = kReplyMagic.size();
  const auto version = take<std::uint32_t>(bytes, at);
  if (version != kReplyVersion) bad("version " + std::to_string(version));
  (void)take<std::uint32_t>(bytes, at);
  const auto nv = take<std::uint64_t>(bytes, at);
  const auto nt = take<std::uint64_t>(bytes, at);
  const auto dropped = take<std::uint64_t>(bytes, at);
  if (nt > limits.max_triangles || dropped > limits.max_triangles ||
      nv > 3 * std::uint64_t{limits.max_triangles} + 3) {
    bad("counts beyond the limits: " + std::to_string(nv) + " vertices, " + std::to_string(nt) +
        " triangles, " + std::to_string(dropped) + " dropped");
  }
  const std::uint64_t want = kReplyHeaderBytes + nv * 24 + nt * 12;
  if (bytes.size() != want) {
    bad(std::to_string(bytes.size()) + " bytes where its counts need " + std::to_string(want));
  }
  Mesh m;
  m.dropped_degenerate = dropped;
  m.vertices_m.resize(nv);
  for (auto& v : m.vertices_m) {
    double xyz[3];
    std::memcpy(xyz, bytes.data() + at, sizeof xyz);
    at += sizeof xyz;
    v = Eigen::Vector3d(xyz[0], xyz[1], xyz[2]);
  }
  m.triangles.resize(nt);
  for (auto& t : m.triangles) {
    std::memcpy(t.data(), bytes.data() + at, 12);
    at += 12;
  }
  return m;
}

namespace {

/// The limits the isolated import runs under, checked before anything starts.
void check_import_limits(const std::filesystem::path& path, const MeshLimits& limits) {
  if (!(limits.import_timeout_s >= kMinImportTimeoutS &&
        limits.import_timeout_s <= kMaxImportTimeoutS)) {
    mesh_fail(path, "mesh import timeout " + format_seconds(limits.import_timeout_s) +
                        " s is outside [" + format_seconds(kMinImportTimeoutS) + ", " +
                        format_seconds(kMaxImportTimeoutS) + "]");
  }
  if (limits.import_memory_bytes < kMinImportMemoryBytes) {
    mesh_fail(path, "mesh import memory limit " + std::to_string(limits.import_memory_bytes) +
                        " bytes is below " + std::to_string(kMinImportMemoryBytes));
  }
}

/// hapticd-mesh-import's command line (argv[0] the importer), its CPU limit `cpu_s`.
std::vector<std::string> importer_arguments(const std::filesystem::path& path, LengthUnit units,
                                            double scale, const MeshLimits& limits,
                                            long long cpu_s) {
  return {limits.importer_path.string(),
          path.string(),
          std::string(units_name(units)),
          format_double(scale),
          std::to_string(limits.max_file_bytes),
          std::to_string(limits.max_triangles),
          format_double(limits.max_abs_coordinate_m),
          std::to_string(limits.import_memory_bytes),
          std::to_string(cpu_s)};
}

/// Starts the importer (`args`, argv[0] its path) into `child`: stdin /dev/null, stdout and
/// stderr to the pipes' write ends, no other descriptor.
void spawn_importer(const std::filesystem::path& path, std::vector<std::string>& args,
                    const UniqueFd& out_w, const UniqueFd& err_w, Child& child) {
  std::vector<char*> argv;
  for (auto& a : args)
    argv.push_back(a.data());
  argv.push_back(nullptr);
  SpawnAttr sa;
  posix_spawn_file_actions_addopen(&sa.actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&sa.actions, out_w.get(), 1);
  posix_spawn_file_actions_adddup2(&sa.actions, err_w.get(), 2);
  posix_spawn_file_actions_addclosefrom_np(&sa.actions, 3);
  // The daemon blocks its signals for signalfd and may run this on a real-time thread: the
  // importer starts with no signal blocked, default dispositions and the normal scheduler.
  sigset_t none, all;
  sigemptyset(&none);
  sigfillset(&all);
  posix_spawnattr_setsigmask(&sa.attr, &none);
  posix_spawnattr_setsigdefault(&sa.attr, &all);
  // (Only when this thread is not on the normal scheduler already: nothing to change then.)
  short flags = POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF;
  int policy = SCHED_OTHER;
  sched_param sp{};
  if (::pthread_getschedparam(::pthread_self(), &policy, &sp) == 0 && policy != SCHED_OTHER) {
    sp.sched_priority = 0;
    posix_spawnattr_setschedpolicy(&sa.attr, SCHED_OTHER);
    posix_spawnattr_setschedparam(&sa.attr, &sp);
    flags |= POSIX_SPAWN_SETSCHEDULER;
  }
  posix_spawnattr_setflags(&sa.attr, flags);
  const int rc =
      ::posix_spawn(&child.pid, args.front().c_str(), &sa.actions, &sa.attr, argv.data(), environ);
  if (rc != 0) {
    child.pid = -1;
    mesh_fail(path, "cannot start the mesh importer '" + args.front() + "': " + std::strerror(rc));
  }
}

/// The running import's deadline and the loader's say: either ends it with the importer killed.
struct ImportWatch {
  const std::filesystem::path& path;
  const MeshLimits& limits;
  Clock::time_point deadline;
  Child& child;

  [[noreturn]] void timed_out() const {
    child.kill_and_reap();
    mesh_fail(path, "mesh import timed out after " + format_seconds(limits.import_timeout_s) +
                        " s (importer killed)");
  }
  void keep_waiting() const {
    if (!limits.on_wait || limits.on_wait()) return;
    child.kill_and_reap();
    mesh_fail(path, "mesh import abandoned by the loader (importer killed)");
  }
};

struct ImporterOutput {
  std::string out;  ///< the reply, at most max_reply_bytes(limits)
  std::string err;  ///< the first kMaxStderrBytes of stderr
};

/// Reads both streams to their ends against the deadline.
ImporterOutput read_importer_output(const ImportWatch& watch, UniqueFd& out_r, UniqueFd& err_r) {
  const std::uintmax_t max_out = max_reply_bytes(watch.limits);
  ImporterOutput got_all;
  std::vector<char> buf(64 * 1024);
  while (out_r || err_r) {
    const auto left = watch.deadline - Clock::now();
    if (left <= Clock::duration::zero()) watch.timed_out();
    const auto ms = std::chrono::ceil<std::chrono::milliseconds>(left).count();
    std::array<pollfd, 2> fds{};
    nfds_t n = 0;
    for (int fd : {out_r.get(), err_r.get()}) {
      if (fd >= 0) fds[n++] = pollfd{fd, POLLIN, 0};
    }
    const int r = ::poll(fds.data(), n, static_cast<int>(std::min<long long>(ms, kWaitSliceMs)));
    watch.keep_waiting();
    if (r < 0) {
      if (errno == EINTR) continue;
      mesh_fail(watch.path,
                std::string("poll on the mesh importer failed: ") + std::strerror(errno));
    }
    for (nfds_t i = 0; i < n; ++i) {
      if (fds[i].revents == 0) continue;
      UniqueFd& f = fds[i].fd == out_r.get() ? out_r : err_r;
      const ssize_t got = ::read(f.get(), buf.data(), buf.size());
      if (got < 0 && (errno == EINTR || errno == EAGAIN)) continue;
      if (got <= 0) {
        f.reset();  // EOF (or a read error: treated as the end of that stream)
        continue;
      }
      const auto g = static_cast<std::size_t>(got);
      if (&f == &out_r) {
        if (got_all.out.size() + g > max_out) {
          watch.child.kill_and_reap();
          mesh_fail(watch.path, "mesh importer sent a malformed reply (more than the " +
                                    std::to_string(max_out) +
                                    " bytes a mesh within the limits needs)");
        }
        got_all.out.append(buf.data(), g);
      } else if (got_all.err.size() < kMaxStderrBytes) {
        got_all.err.append(buf.data(), std::min(g, kMaxStderrBytes - got_all.err.size()));
      }
    }
  }
  return got_all;
}

/// Both streams closed: waits for the exit, still against the deadline; the wait status.
int wait_importer_exit(const ImportWatch& watch) {
  int status = 0;
  unsigned spins = 0;
  for (;;) {
    const pid_t w = ::waitpid(watch.child.pid, &status, WNOHANG);
    if (w == watch.child.pid) break;
    if (w < 0 && errno != EINTR) {
      const int e = errno;
      watch.child.pid = -1;  // not ours to reap any more (ECHILD)
      mesh_fail(watch.path, std::string("cannot wait for the mesh importer: ") + std::strerror(e));
    }
    if (Clock::now() >= watch.deadline) watch.timed_out();
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    if (++spins % kWaitSliceMs == 0) watch.keep_waiting();
  }
  watch.child.pid = -1;  // reaped
  return status;
}

/// Throws unless the importer exited 0: a signal (SIGXCPU: over its CPU limit), its own message
/// (exit 1), or another exit status; `err` its stderr.
void check_importer_status(const std::filesystem::path& path, const std::string& importer,
                           int status, const std::string& err, long long cpu_s) {
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    if (sig == SIGXCPU) {
      mesh_fail(path, "mesh import used more than " + std::to_string(cpu_s) +
                          " s of CPU (importer killed)");
    }
    mesh_fail(path, "mesh importer crashed (signal " + std::to_string(sig) + ")" +
                        (err.empty() ? "" : ": " + err));
  }
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (code == 1 && !err.empty()) {
    // The helper's own message names the file already; anything else gets it added.
    if (err.find(path.string()) != std::string::npos) throw SceneError(err);
    mesh_fail(path, "mesh importer: " + err);
  }
  if (code != 0) {
    mesh_fail(path, "mesh importer '" + importer + "' failed (exit status " + std::to_string(code) +
                        ")" + (err.empty() ? "" : ": " + err));
  }
}

}  // namespace

Mesh import_isolated(const std::filesystem::path& path, LengthUnit units, double scale,
                     const MeshLimits& limits) {
  check_import_limits(path, limits);
  // The CPU limit backs the wall-clock deadline up: the importer dies on its own even if we do.
  const auto cpu_s = static_cast<long long>(std::ceil(limits.import_timeout_s)) + 1;
  std::vector<std::string> args = importer_arguments(path, units, scale, limits, cpu_s);

  UniqueFd out_r, out_w, err_r, err_w;
  make_pipe(path, out_r, out_w);
  make_pipe(path, err_r, err_w);

  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(limits.import_timeout_s));
  Child child;
  spawn_importer(path, args, out_w, err_w, child);
  out_w.reset();
  err_w.reset();

  const ImportWatch watch{path, limits, deadline, child};
  ImporterOutput output = read_importer_output(watch, out_r, err_r);
  const int status = wait_importer_exit(watch);
  check_importer_status(path, args.front(), status, trimmed(std::move(output.err)), cpu_s);
  Mesh mesh = decode_reply(path, output.out, limits);
  check_mesh(path, mesh, limits);
  return mesh;
}

}  // namespace detail

std::filesystem::path default_mesh_importer() {
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec || exe.empty()) return {};
  return exe.parent_path() / kMeshImporterName;
}

}  // namespace hapticd::collision
