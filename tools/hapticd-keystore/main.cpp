// hapticd-keystore: makes the DDS Security keystore of hapticd (SROS2's layout; docs/SECURITY.md).
//   hapticd-keystore create DIR [--protection encrypt|sign|none]
//   hapticd-keystore enclave DIR NAME --role daemon|operator|viewer|recorder
// Exit status: 0 done, 1 refused or failed (the message names the file or value), 2 usage.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>

#include "hapticd/tools/cli.hpp"
#include "keystore.hpp"

int main(int argc, char** argv) {
  namespace ks = hapticd::tools::keystore;
  CLI::App app{
      "Makes hapticd's DDS Security keystore (SROS2 layout): a CA, the signed governance, and one "
      "enclave per participant identity with permissions from its role (default deny)."};
  app.require_subcommand(1);
  std::string dir;
  std::string name;
  std::string role;
  std::string protection = "encrypt";
  int days = 3650;

  CLI::App* create = app.add_subcommand("create", "create a keystore in DIR (new or empty folder)");
  create->add_option("dir", dir, "the keystore folder")->required();
  create
      ->add_option("--protection", protection,
                   "topic data and metadata: encrypt (default), sign or none; discovery and "
                   "liveliness are always encrypted, RTPS messages signed")
      ->check(CLI::IsMember({"encrypt", "sign", "none"}));
  create->add_option("--days", days, "validity of the CA certificate (days)")
      ->check(CLI::Range(1, 36500));

  CLI::App* enclave = app.add_subcommand("enclave", "add enclave NAME (e.g. /hapticd/viewer)");
  enclave->add_option("dir", dir, "the keystore folder")->required();
  enclave->add_option("name", name, "the enclave path, e.g. /hapticd/viewer")->required();
  enclave->add_option("--role", role, "daemon, operator, viewer or recorder")
      ->required()
      ->check(CLI::IsMember({"daemon", "operator", "viewer", "recorder"}));
  enclave->add_option("--days", days, "validity of the certificate and permissions (days)")
      ->check(CLI::Range(1, 36500));

  if (const auto rc = hapticd::tools::parse_args(app, argc, argv)) return *rc;
  try {
    if (create->parsed()) {
      ks::create(dir, {ks::parse_protection(protection), days});
      std::printf("keystore created in %s (topic data %s)\n", dir.c_str(),
                  std::string(ks::protection_name(ks::parse_protection(protection))).c_str());
    } else {
      ks::add_enclave(dir, name, {ks::parse_role(role), days});
      std::printf("enclave %s (role %s) added to %s\n", name.c_str(), role.c_str(), dir.c_str());
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
}
