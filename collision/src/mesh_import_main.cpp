// hapticd-mesh-import: imports one mesh with assimp (load_mesh in-process, with its checks) under
// its own memory and CPU limits, and writes the mesh to stdout in the reply format of
// mesh_import.hpp. load_mesh runs it when MeshLimits::importer_path is set, so that a malformed
// file that hangs or crashes assimp (5.2.5's PLY importer spins forever on some; found by
// fuzz_mesh_loader) takes this process down, not the daemon.
//   hapticd-mesh-import MESH UNITS SCALE MAX_FILE_BYTES MAX_TRIANGLES MAX_ABS_COORDINATE_M
//                       MEMORY_BYTES CPU_S
// Exit 0: the reply on stdout. Exit 1: the error (naming MESH) on stderr. Exit 2: bad arguments.
#include <sys/resource.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <new>
#include <string>
#include <string_view>

#include "hapticd/collision/scene.hpp"
#include "mesh_import.hpp"

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define HAPTICD_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define HAPTICD_SANITIZED 1
#endif
#endif

namespace hc = hapticd::collision;

namespace {

int usage(const char* why, const char* arg) {
  std::fprintf(stderr,
               "hapticd-mesh-import: %s '%s'\nusage: hapticd-mesh-import MESH UNITS(m|cm|mm|in) "
               "SCALE MAX_FILE_BYTES MAX_TRIANGLES MAX_ABS_COORDINATE_M MEMORY_BYTES CPU_S\n",
               why, arg);
  return 2;
}

template <typename T>
bool parse(std::string_view s, T& out) {
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return !s.empty() && ec == std::errc{} && p == s.data() + s.size();
}

bool write_all(int fd, const std::string& bytes) {
  std::size_t at = 0;
  while (at < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + at, bytes.size() - at);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    at += static_cast<std::size_t>(n);
  }
  return true;
}

int run(int argc, char** argv) {
  if (argc != 9) return usage("expected 8 arguments, got", std::to_string(argc - 1).c_str());
  const std::string mesh = argv[1];
  const auto units = hc::detail::units_from_name(argv[2]);
  if (!units) return usage("bad UNITS", argv[2]);
  hc::MeshLimits limits;
  double scale = 0.0;
  std::uintmax_t memory = 0;
  unsigned long long cpu_s = 0;
  if (!parse(argv[3], scale) || !std::isfinite(scale)) return usage("bad SCALE", argv[3]);
  if (!parse(argv[4], limits.max_file_bytes)) return usage("bad MAX_FILE_BYTES", argv[4]);
  if (!parse(argv[5], limits.max_triangles)) return usage("bad MAX_TRIANGLES", argv[5]);
  if (!parse(argv[6], limits.max_abs_coordinate_m) || !std::isfinite(limits.max_abs_coordinate_m))
    return usage("bad MAX_ABS_COORDINATE_M", argv[6]);
  if (!parse(argv[7], memory) || memory < hc::kMinImportMemoryBytes)
    return usage("bad MEMORY_BYTES", argv[7]);
  if (!parse(argv[8], cpu_s) || cpu_s == 0) return usage("bad CPU_S", argv[8]);
  limits.importer_path.clear();  // this process is the isolation: import in-process

  // Limits before assimp sees the file. A crash leaves no core file behind.
  const rlimit core{0, 0};
  const rlimit cpu{static_cast<rlim_t>(cpu_s), static_cast<rlim_t>(cpu_s + 1)};
  if (::setrlimit(RLIMIT_CORE, &core) != 0 || ::setrlimit(RLIMIT_CPU, &cpu) != 0) {
    std::fprintf(stderr, "%s: mesh importer cannot set its limits: %s\n", mesh.c_str(),
                 std::strerror(errno));
    return 1;
  }
#ifndef HAPTICD_SANITIZED
  // (Not under ASan/TSan: their shadow memory alone is terabytes of address space.)
  const rlimit as{static_cast<rlim_t>(memory), static_cast<rlim_t>(memory)};
  if (::setrlimit(RLIMIT_AS, &as) != 0) {
    std::fprintf(stderr, "%s: mesh importer cannot set its memory limit: %s\n", mesh.c_str(),
                 std::strerror(errno));
    return 1;
  }
#endif
  try {
    const hc::Mesh m = hc::load_mesh(mesh, *units, scale, limits);
    if (!write_all(STDOUT_FILENO, hc::detail::encode_reply(m))) {
      std::fprintf(stderr, "%s: mesh importer cannot write its reply: %s\n", mesh.c_str(),
                   std::strerror(errno));
      return 1;
    }
    return 0;
  } catch (const hc::SceneError& e) {
    // assimp turns an allocation failure into "cannot import: std::bad_alloc": say which limit.
    const bool oom = std::string_view(e.what()).find("bad_alloc") != std::string_view::npos;
    std::fprintf(stderr, oom ? "%s (mesh import memory limit: %ju bytes)\n" : "%s\n", e.what(),
                 memory);
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "%s: mesh import ran out of memory (limit %ju bytes)\n", mesh.c_str(),
                 memory);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: mesh import failed: %s\n", mesh.c_str(), e.what());
  }
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  const int rc = run(argc, argv);
  // _exit: a one-shot process, and assimp 5.2.5 leaks on some malformed files (fuzz_mesh_loader).
  // Under ASan, LeakSanitizer's exit-time report would replace the exit status and bury the
  // error on stderr; the in-process path keeps its leak checks in the tests and the fuzzer.
  std::fflush(nullptr);
  ::_exit(rc);
}
