// Scene files and mesh loading: formats, units, and every error naming its file (and key).
#include "hapticd/collision/scene.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <string>

namespace hc = hapticd::collision;
namespace fs = std::filesystem;

namespace {

class SceneFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        fs::temp_directory_path() /
        ("hapticd_scene_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
         "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path write(const std::string& name, const std::string& text) {
    fs::path p = dir_ / name;
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }

  /// Expects load_mesh to throw a message naming the file and containing `part`.
  void expect_mesh_error(const fs::path& p, const std::string& part,
                         const hc::MeshLimits& limits = {}) {
    try {
      (void)hc::load_mesh(p, hc::LengthUnit::kMetre, 1.0, limits);
      FAIL() << "no error for " << p;
    } catch (const hc::SceneError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(p.string()), std::string::npos) << what;
      EXPECT_NE(what.find(part), std::string::npos) << what;
    }
  }

  void expect_scene_error(const std::string& text, const std::string& part) {
    try {
      (void)hc::parse_scene(text, "scenes/t.ini", dir_);
      FAIL() << "no error for:\n" << text;
    } catch (const hc::SceneError& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.rfind("scenes/t.ini:", 0), 0u) << what;
      EXPECT_NE(what.find(part), std::string::npos) << what;
    }
  }

  fs::path dir_;
};

// A unit tetrahedron (4 triangles) in each format.
const char* kObj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
const char* kStl =
    "solid t\n"
    "facet normal 0 0 -1\nouter loop\nvertex 0 0 0\nvertex 0 1 0\nvertex 1 0 0\nendloop\nendfacet\n"
    "facet normal 0 -1 0\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 0 1\nendloop\nendfacet\n"
    "facet normal -1 0 0\nouter loop\nvertex 0 0 0\nvertex 0 0 1\nvertex 0 1 0\nendloop\nendfacet\n"
    "facet normal 1 1 1\nouter loop\nvertex 1 0 0\nvertex 0 1 0\nvertex 0 0 1\nendloop\nendfacet\n"
    "endsolid t\n";
const char* kPly =
    "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float "
    "z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n0 "
    "0 "
    "1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";

// glTF 2.0 with an embedded buffer: 4 float3 positions (48 bytes) + 12 uint16 indices (24 bytes).
std::string gltf_tetrahedron() {
  const unsigned char bytes[72] = {
      0, 0, 0, 0, 0, 0, 0,    0,    0, 0, 0, 0, 0, 0, 0x80, 0x3f, 0, 0, 0, 0, 0, 0, 0,    0,
      0, 0, 0, 0, 0, 0, 0x80, 0x3f, 0, 0, 0, 0, 0, 0, 0,    0,    0, 0, 0, 0, 0, 0, 0x80, 0x3f,
      0, 0, 2, 0, 1, 0, 0,    0,    1, 0, 3, 0, 0, 0, 3,    0,    2, 0, 1, 0, 2, 0, 3,    0};
  static constexpr char kB64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string b64;
  for (int i = 0; i < 72; i += 3) {
    const unsigned v = (bytes[i] << 16) | (bytes[i + 1] << 8) | bytes[i + 2];
    for (int k = 3; k >= 0; --k)
      b64 += kB64[(v >> (6 * k)) & 63];
  }
  return R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
"meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1}]}],
"buffers":[{"byteLength":72,"uri":"data:application/octet-stream;base64,)" +
         b64 + R"("}],
"bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":48},{"buffer":0,"byteOffset":48,"byteLength":24}],
"accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[1,1,1]},
{"bufferView":1,"componentType":5123,"count":12,"type":"SCALAR"}]})";
}

}  // namespace

TEST_F(SceneFiles, EveryFormatLoadsTheSameTetrahedron) {
  for (const auto& [name, text] : std::vector<std::pair<std::string, std::string>>{
           {"t.obj", kObj}, {"t.stl", kStl}, {"t.ply", kPly}, {"t.gltf", gltf_tetrahedron()}}) {
    SCOPED_TRACE(name);
    const hc::Mesh m = hc::load_mesh(write(name, text), hc::LengthUnit::kMillimetre, 2.0);
    EXPECT_EQ(m.triangles.size(), 4u);
    EXPECT_EQ(m.vertices_m.size(), 4u);
    Eigen::AlignedBox3d box;
    for (const auto& v : m.vertices_m)
      box.extend(v);
    // 1 unit = 1 mm, times scale 2.
    EXPECT_NEAR(box.max().x(), 0.002, 1e-12);
    EXPECT_NEAR(box.max().z(), 0.002, 1e-12);
    EXPECT_NEAR(box.min().y(), 0.0, 1e-12);
  }
}

TEST_F(SceneFiles, MeshErrorsNameTheFile) {
  expect_mesh_error(dir_ / "missing.obj", "not a readable file");
  expect_mesh_error(write("empty.obj", ""), "empty file");
  expect_mesh_error(write("t.xyz", kObj), "unsupported mesh format");
  expect_mesh_error(write("garbage.stl", std::string(300, '\x7f')), "cannot import");
  expect_mesh_error(write("garbage.ply", "ply\nformat nonsense\n"), "cannot import");
  expect_mesh_error(write("nofaces.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"), "no faces");
  expect_mesh_error(write("nan.obj", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), "not finite");
  expect_mesh_error(write("huge.obj", "v 1e30 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), "beyond");
  expect_mesh_error(write("flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n"), "degenerate");
  hc::MeshLimits small;
  small.max_triangles = 3;
  expect_mesh_error(write("many.obj", kObj), "exceed the limit", small);
  small = {};
  small.max_file_bytes = 10;
  expect_mesh_error(write("big.obj", kObj), "exceeds the limit", small);
  const std::string bad_gltf =
      "{\"asset\":{\"version\":\"2.0\"},\"meshes\":[{\"primitives\":[{"
      "\"attributes\":{\"POSITION\":7}}]}]}";
  expect_mesh_error(write("bad.gltf", bad_gltf), "cannot import");
}

TEST_F(SceneFiles, ParsesObjectsWithUnitsPoseStiffnessDamping) {
  const hc::SceneSpec s = hc::parse_scene(
      "# demo\n[scene]\nname = bench\n\n[object.bust]\nmesh = meshes/bust.ply ; comment\n"
      "units = mm\nscale = 2\nposition_m = 0.1 -0.2 0.3\nrotation_rpy_deg = 0 0 90\n"
      "stiffness_n_per_m = 800\ndamping_ns_per_m = 1.5\n[object.shell]\nmesh = /abs/s.obj\n"
      "units = m\nstiffness_n_per_m = 300\n",
      "scenes/t.ini", "/base");
  EXPECT_EQ(s.name, "bench");
  ASSERT_EQ(s.objects.size(), 2u);
  const auto& o = s.objects[0];
  EXPECT_EQ(o.name, "bust");
  EXPECT_EQ(o.mesh_path, fs::path("/base/meshes/bust.ply"));
  EXPECT_EQ(o.units, hc::LengthUnit::kMillimetre);
  EXPECT_EQ(o.scale, 2.0);
  EXPECT_EQ(o.stiffness_n_per_m, 800.0);
  EXPECT_EQ(o.damping_n_s_per_m, 1.5);
  EXPECT_TRUE(o.pose_in_world.translation().isApprox(Eigen::Vector3d(0.1, -0.2, 0.3)));
  EXPECT_TRUE((o.pose_in_world.linear() * Eigen::Vector3d::UnitX())
                  .isApprox(Eigen::Vector3d::UnitY(), 1e-12));
  EXPECT_EQ(s.objects[1].mesh_path, fs::path("/abs/s.obj"));
  EXPECT_EQ(s.objects[1].damping_n_s_per_m, 0.0);
}

TEST_F(SceneFiles, SceneErrorsNameLineKeyAndValue) {
  const std::string head = "[object.a]\nmesh = a.obj\nunits = mm\n";
  expect_scene_error(head + "stiffness_n_per_m = stiff\n", ":4: key 'stiffness_n_per_m' = 'stiff'");
  expect_scene_error(head + "stiffness_n_per_m = nan\n", "not a finite number");
  expect_scene_error(head + "stiffness_n_per_m = -5\n", "out of range");
  expect_scene_error(head + "stiffness_n_per_m = 0\n", "must be > 0");
  expect_scene_error(head + "stiffness_n_per_m = 1e9\n", "out of range");
  expect_scene_error(head + "stiffness_n_per_m = 5\nscale = 0\n", ":5: key 'scale'");
  expect_scene_error(head + "stiffness_n_per_m = 5\nposition_m = 1 2\n", "three numbers");
  expect_scene_error(head + "stiffness_n_per_m = 5\nposition_m = 1 2 3 4\n", "three numbers");
  expect_scene_error(head + "stiffness_n_per_m = 5\nposition_m = 1 2 1e300\n", "out of range");
  expect_scene_error(head + "stiffness_n_per_m = 5\ncolour = red\n", ":5: unknown key 'colour'");
  expect_scene_error(
      head + "stiffness_n_per_m = 5\nunits = in\n",
      ":5: key 'object.a.units' = 'in': duplicate key in [object.a] (first on line 3)");
  expect_scene_error(head, ":1: [object.a]: missing key 'stiffness_n_per_m'");
  expect_scene_error("[object.a]\nunits = mm\nstiffness_n_per_m = 5\n", "missing key 'mesh'");
  expect_scene_error("[object.a]\nmesh = a.obj\nunits = km\n", "key 'units' = 'km'");
  expect_scene_error("[scene]\nname = x\n", "no [object.NAME] section");
  expect_scene_error("[objects.a]\n", ":1: unknown section");
  expect_scene_error("[object.a b]\n", "only [A-Za-z0-9_-]");
  expect_scene_error("[object.a\n", ":1: unterminated section header");
  expect_scene_error("key = 1\n", ":1: key 'key' outside any [section]");
  expect_scene_error("[object.a]\njunk\n", ":2: expected 'key = value'");
  expect_scene_error(head + "stiffness_n_per_m = 5\n[object.a]\n",
                     ":5: duplicate section [object.a] (first on line 1)");
  expect_scene_error(std::string("[object.a]\nmesh = a\0b\n", 22), ":2: control byte 0 in line");
  std::string many;
  for (int i = 0; i <= 64; ++i) {
    many += "[object.o" + std::to_string(i) + "]\nmesh = a.obj\nunits = m\nstiffness_n_per_m = 1\n";
  }
  expect_scene_error(many, "more than 64 objects");
}

TEST_F(SceneFiles, LoadSceneResolvesMeshesAndNamesTheSceneOnMeshErrors) {
  fs::create_directories(dir_ / "meshes");
  write("meshes/t.obj", kObj);
  const fs::path scene = write("s.ini",
                               "[object.tet]\nmesh = meshes/t.obj\nunits = cm\nposition_m = 1 0 "
                               "0\nstiffness_n_per_m = 400\n");
  const hc::Scene s = hc::load_scene(scene);
  ASSERT_EQ(s.objects.size(), 1u);
  EXPECT_EQ(s.find("tet"), 0);
  EXPECT_EQ(s.find("nope"), -1);
  EXPECT_NEAR(s.objects[0].world_bounds_m.min().x(), 1.0, 1e-12);
  EXPECT_NEAR(s.objects[0].world_bounds_m.max().x(), 1.01, 1e-12);

  const fs::path bad = write(
      "bad.ini", "[object.tet]\nmesh = meshes/none.obj\nunits = cm\nstiffness_n_per_m = 400\n");
  try {
    (void)hc::load_scene(bad);
    FAIL();
  } catch (const hc::SceneError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(bad.string() + ":2: key 'mesh'"), std::string::npos) << what;
    EXPECT_NE(what.find("none.obj"), std::string::npos) << what;
  }
  const fs::path far =
      write("far.ini",
            "[object.tet]\nmesh = meshes/t.obj\nunits = m\nscale = 50\nposition_m = 90 0 0\n"
            "stiffness_n_per_m = 400\n");
  EXPECT_THROW((void)hc::load_scene(far), hc::SceneError);
}
