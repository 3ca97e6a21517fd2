// Keystores made wrong on purpose, for the DDS Security tests and benchmarks: an enclave's signed
// permissions edited after signing (the signature no longer verifies), or rewritten and properly
// re-signed by the keystore's CA with the openssl tool (expired, or wider grants).
#pragma once

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "keystore.hpp"
#include "run_tool.hpp"
#include "test_files.hpp"

namespace hapticd::test {

/// Replaces a file (the keystore writes its files read-only for others, and links some).
inline void replace_file(const std::filesystem::path& p, const std::string& text) {
  std::filesystem::remove(p);
  std::ofstream(p) << text;
}

/// Edits `enclave_dir`'s signed permissions.p7s to allow everything by default: tampered.
inline void tamper_permissions(const std::filesystem::path& enclave_dir) {
  const auto p7s = enclave_dir / "permissions.p7s";
  std::string text = read_file(p7s);
  const std::string deny = "<default>DENY</default>";
  const auto at = text.find(deny);
  if (at == std::string::npos) throw std::runtime_error(p7s.string() + ": no " + deny);
  text.replace(at, deny.size(), "<default>ALLOW</default>");
  replace_file(p7s, text);
}

/// Writes `xml` as `enclave_dir`'s permissions.xml and signs it as permissions.p7s with the CA of
/// `keystore` (openssl smime -sign -text, SHA-256, as the spec signs them); throws with openssl's
/// message when that fails.
inline void resign_permissions(const std::filesystem::path& keystore,
                               const std::filesystem::path& enclave_dir, const std::string& xml) {
  replace_file(enclave_dir / "permissions.xml", xml);
  std::filesystem::remove(enclave_dir / "permissions.p7s");
  const auto r =
      daemon::dds::test::run_command({"/usr/bin/openssl", "smime", "-sign", "-text", "-md",
                                      "sha256", "-in", (enclave_dir / "permissions.xml").string(),
                                      "-out", (enclave_dir / "permissions.p7s").string(), "-signer",
                                      (keystore / "public/ca.cert.pem").string(), "-inkey",
                                      (keystore / "private/ca.key.pem").string()},
                                     std::chrono::seconds(30));
  if (r.exit_code != 0) {
    throw std::runtime_error("openssl smime -sign " + (enclave_dir / "permissions.xml").string() +
                             ": " + r.err);
  }
}

/// The keystores the DDS Security tests run against, made below `dir`: `dir`/ks, a CA with the
/// enclaves /hapticd/daemon, /hapticd/operator, /hapticd/viewer and /hapticd/tampered (a viewer
/// whose signed permissions were edited after signing: tamper_permissions), and `dir`/other-ca,
/// another CA with an operator of its own.
inline void make_test_keystores(const std::filesystem::path& dir) {
  namespace ks = tools::keystore;
  const auto a = dir / "ks";
  const auto b = dir / "other-ca";
  ks::create(a);
  ks::add_enclave(a, "/hapticd/daemon", {ks::Role::daemon});
  ks::add_enclave(a, "/hapticd/operator", {ks::Role::op});
  ks::add_enclave(a, "/hapticd/viewer", {ks::Role::viewer});
  ks::add_enclave(a, "/hapticd/tampered", {ks::Role::viewer});
  ks::create(b);
  ks::add_enclave(b, "/hapticd/operator", {ks::Role::op});
  tamper_permissions(a / "enclaves/hapticd/tampered");
}

}  // namespace hapticd::test
