// tools/common's --mesh-importer option (hapticd-touch, hapticd-explore): its default, what it
// parses, and the refusal of an empty importer with the tool's name.
#include "hapticd/tools/mesh_importer.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace {

using hapticd::tools::add_mesh_importer_option;
using hapticd::tools::use_mesh_importer;

TEST(MeshImporterOption, DefaultsToTheImporterNextToTheProgram) {
  CLI::App app;
  std::string path = "left over";
  add_mesh_importer_option(app, path);
  std::vector<std::string> args;  // CLI11 takes them last first
  app.parse(args);
  EXPECT_EQ(path, hapticd::collision::default_mesh_importer().string());
  EXPECT_FALSE(path.empty()) << "/proc/self/exe is readable here";
}

TEST(MeshImporterOption, TakesTheGivenImporter) {
  CLI::App app;
  std::string path;
  add_mesh_importer_option(app, path);
  std::vector<std::string> args{"/opt/x/hapticd-mesh-import", "--mesh-importer"};
  app.parse(args);
  EXPECT_EQ(path, "/opt/x/hapticd-mesh-import");
  hapticd::collision::MeshLimits limits;
  EXPECT_TRUE(use_mesh_importer("hapticd-touch", path, limits));
  EXPECT_EQ(limits.importer_path, "/opt/x/hapticd-mesh-import");
}

TEST(MeshImporterOption, RefusesAnEmptyImporterNamingTheTool) {
  hapticd::collision::MeshLimits limits;
  limits.importer_path = "/before";
  testing::internal::CaptureStderr();
  EXPECT_FALSE(use_mesh_importer("hapticd-explore", "", limits));
  EXPECT_EQ(testing::internal::GetCapturedStderr(),
            "hapticd-explore: cannot find hapticd-mesh-import; use --mesh-importer\n");
  EXPECT_EQ(limits.importer_path, "/before") << "left as it was";
}

}  // namespace
