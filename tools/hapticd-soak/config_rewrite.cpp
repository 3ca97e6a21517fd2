#include "config_rewrite.hpp"

#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/common/ini.hpp"

namespace hapticd::soak::detail {
namespace fs = std::filesystem;

std::string absolute_items(const fs::path& config_dir, const std::string& value) {
  std::string out;
  std::size_t pos = 0;
  while (pos <= value.size()) {
    std::size_t end = value.find(' ', pos);
    if (end == std::string::npos) end = value.size();
    std::string item = value.substr(pos, end - pos);
    const auto eq = item.find('=');
    if (eq != std::string::npos && eq + 1 < item.size() && item[eq + 1] != '/') {
      const fs::path rel = config_dir / item.substr(eq + 1);
      std::error_code ec;
      if (fs::is_regular_file(rel, ec)) item = item.substr(0, eq + 1) + rel.string();
    }
    out += (out.empty() ? "" : " ") + item;
    pos = end + 1;
  }
  return out;
}

std::string soak_config(const fs::path& config_dir, const std::string& file,
                        const std::map<std::string, std::string>& set) {
  common::IniFile ini = common::IniFile::load((config_dir / file).string());
  std::map<std::string, std::string> changes = set;
  for (const auto& sec : ini.sections()) {
    for (const auto& e : sec.entries) {
      const std::string full = sec.name + "." + e.key;
      const fs::path rel = config_dir / e.value;
      if (!set.contains(full) && !e.value.empty() && e.value.front() != '/' && fs::exists(rel) &&
          fs::is_regular_file(rel)) {
        changes[full] = rel.string();
      } else if ((e.key == "plugin_config" || e.key.ends_with(".plugin_config")) &&
                 !set.contains(full)) {
        // A plug-in's KEY=PATH items (the sim plug-in's motion=) are relative to the config too.
        if (std::string v = absolute_items(config_dir, e.value); v != e.value) changes[full] = v;
      }
    }
  }
  std::map<std::string, std::string> added;  // keys the file lacks (fingers.plugin_config)
  for (const auto& [full, value] : changes) {
    // The file's longest section the name starts with ([hand.left] for hand.left.glove.device);
    // else up to its last dot.
    std::size_t dot = full.rfind('.');
    std::size_t longest = 0;
    for (const auto& sec : ini.sections()) {
      if (sec.name.size() > longest && full.size() > sec.name.size() + 1 &&
          full.compare(0, sec.name.size(), sec.name) == 0 && full[sec.name.size()] == '.') {
        longest = sec.name.size();
        dot = longest;
      }
    }
    const std::string section = full.substr(0, dot);
    const std::string key = full.substr(dot + 1);
    if (ini.find(section, key) != nullptr) {
      ini.set(section, key, value);
    } else {
      added[section] += key + " = " + value + "\n";
    }
  }
  std::string text = ini.format();
  for (const auto& [section, lines] : added) {
    const std::string header = "[" + section + "]\n";
    const auto at = text.find(header);
    if (at == std::string::npos) {
      text += "\n" + header + lines;
    } else {
      text.insert(at + header.size(), lines);
    }
  }
  return text;
}

void write_text(const fs::path& p, const std::string& text) {
  calib::write_file_atomically(p.string(), text);
}

std::string demo_scene(const fs::path& config_dir, const fs::path& hapticd_exe) {
  const fs::path candidates[] = {
      fs::absolute(hapticd_exe).parent_path().parent_path() / "config/scenes/demo.ini",
      config_dir / "scenes/demo.ini",
  };
  std::error_code ec;
  for (const auto& c : candidates) {
    if (fs::is_regular_file(c, ec) &&
        fs::is_regular_file(c.parent_path() / "meshes/demo-sculpture.ply", ec)) {
      return c.string();
    }
  }
  return {};
}

}  // namespace hapticd::soak::detail
