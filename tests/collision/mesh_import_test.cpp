// load_mesh through hapticd-mesh-import (MeshLimits::importer_path): the same mesh as in-process,
// the assimp PLY hang (tests/collision/data, found by fuzz_mesh_loader) killed at the timeout, a
// crashing, a silent and a lying importer each refused with a clear error naming the file, and no
// child process left behind by any of them.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <numbers>
#include <string>

#include "hapticd/collision/scene.hpp"

namespace hc = hapticd::collision;
namespace fs = std::filesystem;

namespace {

const fs::path kImporter = HAPTICD_BIN_DIR "/hapticd-mesh-import";
const fs::path kHangPly = HAPTICD_SOURCE_DIR "/tests/collision/data/assimp-ply-hang.ply";

/// True when this process has no child at all, zombie or running.
bool no_children() {
  int status = 0;
  return ::waitpid(-1, &status, WNOHANG) < 0 && errno == ECHILD;
}

class MeshImport : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(kImporter)) << kImporter << " (target hapticd-mesh-import)";
    dir_ = fs::temp_directory_path() /
           ("hapticd_mesh_import_test_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    isolated_.importer_path = kImporter;
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path write(const std::string& name, const std::string& bytes) {
    const fs::path p = dir_ / name;
    std::ofstream(p, std::ios::binary) << bytes;
    return p;
  }

  /// A shell script standing in for the importer.
  fs::path script(const std::string& name, const std::string& body) {
    const fs::path p = write(name, "#!/bin/sh\n" + body + "\n");
    ::chmod(p.c_str(), 0755);
    return p;
  }

  /// load_mesh's error with `limits`, checked to name `mesh`; "" if it loads.
  static std::string error_of(const fs::path& mesh, const hc::MeshLimits& limits) {
    try {
      (void)hc::load_mesh(mesh, hc::LengthUnit::kMetre, 1.0, limits);
    } catch (const hc::SceneError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(mesh.string()), std::string::npos) << what;
      return what;
    }
    return "";
  }

  fs::path dir_;
  hc::MeshLimits isolated_;
};

// A sphere with a few degenerate triangles appended (dropped in both paths).
std::string sphere_obj(int rings, int segments) {
  std::string s;
  char buf[128];
  for (int i = 0; i <= rings; ++i) {
    for (int j = 0; j < segments; ++j) {
      const double th = std::numbers::pi * i / rings, ph = 2 * std::numbers::pi * j / segments;
      std::snprintf(buf, sizeof buf, "v %.9g %.9g %.9g\n", 37.1 * std::sin(th) * std::cos(ph),
                    37.1 * std::sin(th) * std::sin(ph), 37.1 * std::cos(th));
      s += buf;
    }
  }
  for (int i = 1; i < rings - 1; ++i) {
    for (int j = 0; j < segments; ++j) {
      const int a = i * segments + j + 1, b = i * segments + (j + 1) % segments + 1;
      std::snprintf(buf, sizeof buf, "f %d %d %d\nf %d %d %d\n", a, a + segments, b, b,
                    a + segments, b + segments);
      s += buf;
    }
  }
  s += "v 5 5 5\nv 6 6 6\nv 7 7 7\n";  // collinear: a zero-area triangle
  const int n = (rings + 1) * segments;
  std::snprintf(buf, sizeof buf, "f %d %d %d\n", n + 1, n + 2, n + 3);
  return s + buf;
}

TEST_F(MeshImport, ThroughTheHelperEqualsInProcess) {
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
      "property float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
  for (const fs::path& p : {write("sphere.obj", sphere_obj(24, 32)), write("tet.ply", ply)}) {
    for (auto units : {hc::LengthUnit::kMillimetre, hc::LengthUnit::kInch}) {
      const hc::Mesh a = hc::load_mesh(p, units, 1.7);
      const hc::Mesh b = hc::load_mesh(p, units, 1.7, isolated_);
      ASSERT_GT(a.triangles.size(), 3u) << p;
      EXPECT_EQ(a.vertices_m, b.vertices_m) << p;  // bit for bit
      EXPECT_EQ(a.triangles, b.triangles) << p;
      EXPECT_EQ(a.dropped_degenerate, b.dropped_degenerate) << p;
    }
  }
  EXPECT_EQ(
      hc::load_mesh(dir_ / "sphere.obj", hc::LengthUnit::kMetre, 1.0, isolated_).dropped_degenerate,
      1u);
  EXPECT_TRUE(no_children());
}

TEST_F(MeshImport, TheHelpersErrorsNameTheFile) {
  const auto flat = write("flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n");
  EXPECT_NE(error_of(flat, isolated_).find("degenerate"), std::string::npos);
  const auto far = write("far.obj", "v 1e30 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  EXPECT_NE(error_of(far, isolated_).find("beyond"), std::string::npos);
  const auto junk = write("junk.stl", "this is not an STL file at all");
  EXPECT_NE(error_of(junk, isolated_).find("cannot import"), std::string::npos);
  hc::MeshLimits few = isolated_;
  few.max_triangles = 10;
  EXPECT_NE(error_of(write("big.obj", sphere_obj(24, 32)), few).find("exceed the limit"),
            std::string::npos);
  EXPECT_TRUE(no_children());
}

TEST_F(MeshImport, HangingPlyIsKilledAtTheTimeout) {
  ASSERT_TRUE(fs::exists(kHangPly));
  isolated_.import_timeout_s = 1.0;
  int waits = 0;  // the daemon feeds its watchdog from here
  isolated_.on_wait = [&waits] {
    ++waits;
    return true;
  };
  const auto t0 = std::chrono::steady_clock::now();
  const std::string e = error_of(kHangPly, isolated_);
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_NE(e.find("timed out after 1 s (importer killed)"), std::string::npos) << e;
  EXPECT_GE(took, 1.0);
  EXPECT_LT(took, 2.0);
  EXPECT_GE(waits, 8) << "on_wait not called every ~100 ms";
  EXPECT_TRUE(no_children());
}

TEST_F(MeshImport, OnWaitReturningFalseAbandonsTheImportAtOnce) {
  // The daemon's loader gives up at SIGTERM: the importer is killed and reaped, long before the
  // timeout, and the error says why.
  isolated_.import_timeout_s = 30.0;
  int waits = 0;
  isolated_.on_wait = [&waits] { return ++waits < 3; };
  const auto t0 = std::chrono::steady_clock::now();
  const std::string e = error_of(kHangPly, isolated_);
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_NE(e.find("assimp-ply-hang.ply"), std::string::npos) << e;
  EXPECT_NE(e.find("mesh import abandoned by the loader (importer killed)"), std::string::npos)
      << e;
  EXPECT_EQ(waits, 3);
  EXPECT_LT(took, 2.0);
  EXPECT_TRUE(no_children());
}

TEST_F(MeshImport, ImporterThatClosesItsOutputAndHangsIsKilledToo) {
  isolated_.importer_path = script("hang.sh", "exec >&- 2>&-\nexec sleep 30");
  isolated_.import_timeout_s = 0.5;
  const auto t0 = std::chrono::steady_clock::now();
  const std::string e = error_of(write("m.obj", "v 0 0 0\n"), isolated_);
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_NE(e.find("timed out after 0.5 s"), std::string::npos) << e;
  EXPECT_LT(took, 1.5);
  EXPECT_TRUE(no_children());
}

TEST_F(MeshImport, CrashingImporterNamesTheSignal) {
  isolated_.importer_path = script("crash.sh", "echo 'partial' ; kill -SEGV $$");
  const std::string e = error_of(write("m.obj", "v 0 0 0\n"), isolated_);
  EXPECT_NE(e.find("mesh importer crashed (signal 11)"), std::string::npos) << e;
  EXPECT_TRUE(no_children());
}

TEST_F(MeshImport, GarbageOrFailureFromTheImporterIsAClearError) {
  const auto mesh = write("m.obj", "v 0 0 0\n");
  isolated_.importer_path = script("garbage.sh", "echo 'hello, I am not a mesh'");
  std::string e = error_of(mesh, isolated_);
  EXPECT_NE(e.find("malformed reply"), std::string::npos) << e;
  isolated_.importer_path = script("silent.sh", "exit 0");
  e = error_of(mesh, isolated_);
  EXPECT_NE(e.find("malformed reply (0 bytes"), std::string::npos) << e;
  isolated_.importer_path = script("fail.sh", "echo 'out of cheese' >&2; exit 3");
  e = error_of(mesh, isolated_);
  EXPECT_NE(e.find("failed (exit status 3): out of cheese"), std::string::npos) << e;
  isolated_.importer_path = script("fail1.sh", "echo 'no idea' >&2; exit 1");
  e = error_of(mesh, isolated_);
  EXPECT_NE(e.find("mesh importer: no idea"), std::string::npos) << e;
  isolated_.importer_path = dir_ / "no-such-importer";
  e = error_of(mesh, isolated_);
  EXPECT_NE(e.find("cannot start the mesh importer"), std::string::npos) << e;
  EXPECT_TRUE(no_children());
}

/// A reply in the helper's format (see collision/src/mesh_import.hpp), for lying importers.
std::string reply(const std::vector<std::array<double, 3>>& v,
                  const std::vector<std::array<std::uint32_t, 3>>& t, std::uint64_t nv_claimed) {
  std::string s("hdmesh\0\0", 8);
  auto put = [&s](const void* p, std::size_t n) { s.append(static_cast<const char*>(p), n); };
  const std::uint32_t version = 1, zero = 0;
  const std::uint64_t nt = t.size(), dropped = 0;
  put(&version, 4);
  put(&zero, 4);
  put(&nv_claimed, 8);
  put(&nt, 8);
  put(&dropped, 8);
  for (const auto& x : v)
    put(x.data(), 24);
  for (const auto& x : t)
    put(x.data(), 12);
  return s;
}

TEST_F(MeshImport, WhatTheImporterSendsIsCheckedAgain) {
  const auto mesh = write("m.obj", "v 0 0 0\n");
  auto lying = [&](const std::string& name, const std::string& bytes) {
    const auto data = write(name + ".bin", bytes);
    isolated_.importer_path = script(name + ".sh", "cat '" + data.string() + "'");
    return error_of(mesh, isolated_);
  };
  const std::vector<std::array<double, 3>> tri{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  // Sanity: the well-formed reply loads.
  isolated_.importer_path =
      script("good.sh", "cat '" + write("good.bin", reply(tri, {{0, 1, 2}}, 3)).string() + "'");
  EXPECT_EQ(hc::load_mesh(mesh, hc::LengthUnit::kMetre, 1.0, isolated_).triangles.size(), 1u);

  std::string e = lying("index", reply(tri, {{0, 1, 7}}, 3));
  EXPECT_NE(e.find("triangle 0 indexes a vertex out of range"), std::string::npos) << e;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  e = lying("nan", reply({{0, 0, 0}, {1, nan, 0}, {0, 1, 0}}, {{0, 1, 2}}, 3));
  EXPECT_NE(e.find("vertex 1 is not finite"), std::string::npos) << e;
  e = lying("far", reply({{0, 0, 0}, {1, 0, 0}, {0, 1e6, 0}}, {{0, 1, 2}}, 3));
  EXPECT_NE(e.find("beyond"), std::string::npos) << e;
  e = lying("flat", reply({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}}, {{0, 1, 2}}, 3));
  EXPECT_NE(e.find("degenerate"), std::string::npos) << e;
  e = lying("short", reply(tri, {{0, 1, 2}}, 4));  // claims a 4th vertex it does not send
  EXPECT_NE(e.find("malformed reply"), std::string::npos) << e;
  e = lying("huge", reply(tri, {{0, 1, 2}}, std::uint64_t{1} << 60));
  EXPECT_NE(e.find("counts beyond the limits"), std::string::npos) << e;
  e = lying("empty", reply(tri, {}, 3));
  EXPECT_NE(e.find("empty mesh"), std::string::npos) << e;
  std::string bad_magic = reply(tri, {{0, 1, 2}}, 3);
  bad_magic[0] = 'X';
  e = lying("magic", bad_magic);
  EXPECT_NE(e.find("bad magic"), std::string::npos) << e;
  EXPECT_TRUE(no_children());
}

TEST_F(MeshImport, MemoryLimitBoundsTheImporter) {
  // A 400 x 400 height field: 160k triangles, ~9 MB of OBJ; assimp needs > 64 MiB for it.
  std::string obj;
  char buf[96];
  constexpr int n = 400;
  for (int i = 0; i <= n; ++i) {
    for (int j = 0; j <= n; ++j) {
      std::snprintf(buf, sizeof buf, "v %d %d %.3f\n", i, j, std::sin(i * 0.1) * std::cos(j * 0.1));
      obj += buf;
    }
  }
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const int a = i * (n + 1) + j + 1, c = a + n + 1;
      std::snprintf(buf, sizeof buf, "f %d %d %d\nf %d %d %d\n", a, a + 1, c + 1, a, c + 1, c);
      obj += buf;
    }
  }
  const auto mesh = write("field.obj", obj);
  isolated_.import_memory_bytes = hc::kMinImportMemoryBytes;
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  GTEST_SKIP() << "the helper sets no RLIMIT_AS under sanitizers";
#endif
  const std::string e = error_of(mesh, isolated_);
  EXPECT_NE(e.find("mesh import memory limit: 67108864 bytes"), std::string::npos) << e;
  isolated_.import_memory_bytes = std::uintmax_t{1} << 30;
  EXPECT_EQ(hc::load_mesh(mesh, hc::LengthUnit::kMillimetre, 1.0, isolated_).triangles.size(),
            2u * n * n);
  EXPECT_TRUE(no_children());
}

TEST_F(MeshImport, BadTimeoutOrMemoryLimitIsRefused) {
  const auto mesh = write("m.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  isolated_.import_timeout_s = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(error_of(mesh, isolated_).find("timeout"), std::string::npos);
  isolated_.import_timeout_s = 1.0;
  isolated_.import_memory_bytes = 1000;
  EXPECT_NE(error_of(mesh, isolated_).find("memory limit"), std::string::npos);
}

TEST(MeshImporterPath, DefaultIsNextToTheRunningExecutable) {
  EXPECT_EQ(hc::default_mesh_importer(),
            fs::read_symlink("/proc/self/exe").parent_path() / "hapticd-mesh-import");
}

}  // namespace
