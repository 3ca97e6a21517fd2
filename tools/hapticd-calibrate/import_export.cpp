#include "import_export.hpp"

#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "exit_codes.hpp"
#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/calibration/profiles.hpp"
#include "hapticd/tools/cli.hpp"
#include "hapticd/tools/utc.hpp"
#include "sources.hpp"

namespace hapticd::calibrate {

int run_import_export(int argc, char** argv) {
  const std::string cmd = argv[1];
  std::vector<char*> args(argv + 1, argv + argc);  // "import" or "export" stands for the tool
  CLI::App app{cmd == "import"
                   ? "hapticd-calibrate import: a Shadow Robot YAML or asr .cal calibration into "
                     "a hapticd calibration file"
                   : "hapticd-calibrate export: a hapticd calibration file as Shadow Robot YAML"};
  app.name("hapticd-calibrate " + cmd);
  std::string in_path;
  std::string out_path;
  std::string format;
  std::string user;
  std::string hand = "right";
  std::string glove_id = "imported";
  int sensors = 22;
  std::string config_dir = HAPTICD_DEFAULT_CONFIG_DIR;
  app.add_option("FILE", in_path, "the file to read")->required();
  app.add_option("--config-dir", config_dir, "directory of hapticd's data files");
  if (cmd == "import") {
    app.add_option("--out", out_path, "the hapticd calibration file to write (atomically)")
        ->required();
    app.add_option("--format", format,
                   "shadow-yaml or asr-cal (default: from the name, .yaml/.yml or .cal)")
        ->check(CLI::IsMember({"shadow-yaml", "asr-cal"}));
    app.add_option("--user", user, "whose calibration (default: the --out file's name)");
    app.add_option("--hand", hand, "right or left")->check(CLI::IsMember({"right", "left"}));
    app.add_option("--glove", glove_id, "the glove's identity to record");
    app.add_option("--sensors", sensors, "glove sensor count of a Shadow YAML file")
        ->check(CLI::IsMember({18, 22}));
  } else {
    format = "shadow-yaml";
    app.add_option("--format", format, "shadow-yaml")->check(CLI::IsMember({"shadow-yaml"}));
    app.add_option("--out", out_path, "where to write it (atomically; default: stdout)");
  }
  if (const auto rc = hapticd::tools::parse_args(app, static_cast<int>(args.size()), args.data()))
    return *rc;
  try {
    const calib::GloveProfile glove =
        calib::load_glove_profile(config_dir + "/calibration/cyberglove.ini");
    if (cmd == "export") {
      const calib::Calibration cal = calib::load_calibration(in_path);
      const std::string text = calib::format_shadow_yaml(cal, glove);
      if (out_path.empty()) {
        std::fputs(text.c_str(), stdout);
      } else {
        calib::write_file_atomically(out_path, text);
        std::printf("Wrote %s (shadow-yaml) from %s.\n", out_path.c_str(), in_path.c_str());
      }
      return kExitOk;
    }
    if (format.empty()) {
      const std::string ext = std::filesystem::path(in_path).extension().string();
      if (ext == ".yaml" || ext == ".yml") {
        format = "shadow-yaml";
      } else if (ext == ".cal") {
        format = "asr-cal";
      } else {
        std::cerr << "hapticd-calibrate import: " << in_path
                  << ": cannot tell the format from the name: give --format shadow-yaml or "
                     "--format asr-cal\n";
        return kExitUsage;
      }
    }
    if (user.empty()) user = std::filesystem::path(out_path).stem().string();
    if (!plain_name(user)) {
      std::cerr << "hapticd-calibrate import: user '" << user
                << "': letters, digits, _ - . only (give --user)\n";
      return kExitUsage;
    }
    calib::Calibration cal = format == "shadow-yaml"
                                 ? calib::import_shadow_yaml(in_path, glove, sensors)
                                 : calib::import_asr_cal(in_path, glove);
    cal.meta.user = user;
    cal.meta.hand = hand;
    cal.meta.glove = glove_id;
    cal.meta.created_utc = tools::utc_now();
    calib::save_calibration(out_path, cal);
    int fitted = 0;
    for (const auto src : cal.source)
      fitted += src == calib::SensorSource::kFitted ? 1 : 0;
    std::printf(
        "Imported %s (%s): %d of %d sensors fitted, the rest at factory defaults; saved "
        "%s.\n",
        in_path.c_str(), format.c_str(), fitted, cal.sensor_count, out_path.c_str());
    return kExitOk;
  } catch (const std::exception& e) {
    std::cerr << "hapticd-calibrate " << cmd << ": " << e.what() << "\n";
    return kExitFailed;
  }
}

}  // namespace hapticd::calibrate
