// hapticd-keystore: SROS2's layout, EC P-256 keys, certificates and signed documents that the
// openssl tool verifies against the keystore's CA, role permissions with default deny, and bad
// input refused with a message naming it (nothing changed).
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "daemon_process.hpp"
#include "run_tool.hpp"

namespace hapticd::test {
namespace {

namespace fs = std::filesystem;
using daemon::dds::test::run_tool;

// Runs a shell command; its exit status and combined output.
std::pair<int, std::string> sh(const std::string& command) {
  std::string out;
  std::FILE* p = ::popen((command + " 2>&1").c_str(), "r");
  if (p == nullptr) return {-1, ""};
  char buf[4096];
  while (std::fgets(buf, sizeof buf, p) != nullptr)
    out += buf;
  const int st = ::pclose(p);
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, out};
}

class Keystore : public ::testing::Test {
 protected:
  void SetUp() override {
    ks_ = (dir_.path() / "ks").string();
    const auto c = run_tool("hapticd-keystore", {"create", ks_});
    ASSERT_EQ(c.exit_code, 0) << c.err;
  }
  TempDir dir_;
  std::string ks_;
};

TEST_F(Keystore, CreateMakesTheSros2Layout) {
  const fs::path k = ks_;
  EXPECT_TRUE(fs::is_regular_file(k / "public/ca.cert.pem"));
  EXPECT_TRUE(fs::is_regular_file(k / "private/ca.key.pem"));
  for (const char* l : {"public/identity_ca.cert.pem", "public/permissions_ca.cert.pem"}) {
    EXPECT_TRUE(fs::is_symlink(k / l)) << l;
    EXPECT_EQ(fs::read_symlink(k / l), "ca.cert.pem") << l;
  }
  for (const char* l : {"private/identity_ca.key.pem", "private/permissions_ca.key.pem"}) {
    EXPECT_EQ(fs::read_symlink(k / l), "ca.key.pem") << l;
  }
  EXPECT_EQ(fs::status(k / "private").permissions() & fs::perms::all, fs::perms::owner_all);
  EXPECT_EQ(fs::status(k / "private/ca.key.pem").permissions() & fs::perms::all,
            fs::perms::owner_read | fs::perms::owner_write);
  const std::string gov = read_file(k / "enclaves/governance.xml");
  for (const char* want :
       {"<allow_unauthenticated_participants>false</allow_unauthenticated_participants>",
        "<enable_join_access_control>true</enable_join_access_control>",
        "<discovery_protection_kind>ENCRYPT</discovery_protection_kind>",
        "<liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>",
        "<rtps_protection_kind>SIGN</rtps_protection_kind>",
        "<data_protection_kind>ENCRYPT</data_protection_kind>"}) {
    EXPECT_NE(gov.find(want), std::string::npos) << want;
  }
  // The CA is a self-signed EC P-256 CA; the governance is signed by it (S/MIME, text).
  auto [rc, out] = sh("openssl x509 -noout -text -in " + ks_ + "/public/ca.cert.pem");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("NIST CURVE: P-256"), std::string::npos) << out;
  EXPECT_NE(out.find("CA:TRUE"), std::string::npos) << out;
  std::tie(rc, out) = sh("openssl smime -verify -text -in " + ks_ +
                         "/enclaves/governance.p7s -CAfile " + ks_ + "/public/ca.cert.pem");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("<rtps_protection_kind>SIGN</rtps_protection_kind>"), std::string::npos);
}

TEST_F(Keystore, SignProtectionIsWrittenToTheGovernance) {
  const std::string other = (dir_.path() / "signed").string();
  const auto c = run_tool("hapticd-keystore", {"create", other, "--protection", "sign"});
  ASSERT_EQ(c.exit_code, 0) << c.err;
  const std::string gov = read_file(fs::path(other) / "enclaves/governance.xml");
  EXPECT_NE(gov.find("<data_protection_kind>SIGN</data_protection_kind>"), std::string::npos);
  EXPECT_NE(gov.find("<discovery_protection_kind>ENCRYPT</discovery_protection_kind>"),
            std::string::npos);
}

TEST_F(Keystore, EnclaveHasCertificateKeyAndSignedDefaultDenyPermissions) {
  const auto r =
      run_tool("hapticd-keystore", {"enclave", ks_, "/hapticd/viewer", "--role", "viewer"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string e = ks_ + "/enclaves/hapticd/viewer";
  EXPECT_EQ(fs::read_symlink(e + "/identity_ca.cert.pem"), "../../../public/identity_ca.cert.pem");
  EXPECT_EQ(fs::read_symlink(e + "/permissions_ca.cert.pem"),
            "../../../public/permissions_ca.cert.pem");
  EXPECT_EQ(fs::read_symlink(e + "/governance.p7s"), "../../governance.p7s");
  auto [rc, out] = sh("openssl x509 -noout -subject -nameopt RFC2253 -in " + e + "/cert.pem");
  EXPECT_EQ(out, "subject=CN=/hapticd/viewer\n");
  std::tie(rc, out) =
      sh("openssl verify -CAfile " + e + "/identity_ca.cert.pem " + e + "/cert.pem");
  EXPECT_EQ(rc, 0) << out;
  std::tie(rc, out) = sh("openssl pkey -noout -text -in " + e + "/key.pem");
  EXPECT_NE(out.find("NIST CURVE: P-256"), std::string::npos) << out;
  std::tie(rc, out) = sh("openssl smime -verify -text -in " + e + "/permissions.p7s -CAfile " + e +
                         "/permissions_ca.cert.pem");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("<subject_name>CN=/hapticd/viewer</subject_name>"), std::string::npos) << out;
  const std::string perm = read_file(e + "/permissions.xml");
  EXPECT_NE(perm.find("<grant name=\"/hapticd/viewer\">"), std::string::npos);
  EXPECT_NE(perm.find("<default>DENY</default>"), std::string::npos);
  EXPECT_EQ(perm.find("<publish>"), std::string::npos) << "a viewer publishes nothing";
  EXPECT_NE(perm.find("<topic>hapticd/hand_state</topic>"), std::string::npos);
  EXPECT_EQ(perm.find("hapticd/command"), std::string::npos) << perm;
  // A permissions file edited after signing fails verification.
  std::string p7s = read_file(e + "/permissions.p7s");
  p7s.replace(p7s.find("DENY"), 4, "ALLO");
  std::ofstream(dir_.path() / "edited.p7s") << p7s;
  std::tie(rc, out) =
      sh("openssl smime -verify -text -in " + (dir_.path() / "edited.p7s").string() + " -CAfile " +
         e + "/permissions_ca.cert.pem");
  EXPECT_NE(rc, 0) << out;
}

TEST_F(Keystore, RolesGrantWhatTheyShould) {
  for (const char* role : {"daemon", "operator", "recorder"}) {
    const auto r = run_tool("hapticd-keystore",
                            {"enclave", ks_, std::string("/hapticd/") + role, "--role", role});
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  const auto perm = [&](const char* role) {
    return read_file(ks_ + "/enclaves/hapticd/" + role + "/permissions.xml");
  };
  const std::string op = perm("operator");
  EXPECT_NE(op.find("<publish>\n          <topics>\n            <topic>hapticd/command/request"),
            std::string::npos)
      << op;
  const std::string rec = perm("recorder");
  EXPECT_EQ(rec.find("<publish>"), std::string::npos) << rec;
  EXPECT_NE(rec.find("<topic>hapticd/*</topic>"), std::string::npos) << rec;
  const std::string d = perm("daemon");
  EXPECT_NE(d.find("<subscribe>\n          <topics>\n            <topic>hapticd/command/request"),
            std::string::npos)
      << d;
  // The daemon writes its fault events (hapticd/fault): without the grant its writer is refused.
  EXPECT_NE(d.find("<topic>hapticd/fault</topic>"), std::string::npos) << d;
  // And the RViz-facing topics outside rt/hapticd/ (the URDF and TF): the daemon writes them.
  for (const char* t : {"rt/robot_description", "rt/tf", "rt/tf_static"})
    EXPECT_NE(d.find(std::string("<topic>") + t + "</topic>"), std::string::npos) << t << "\n" << d;
  // A two-hand daemon's per-hand topics (docs/DDS.md, "Two hands"); its rt/hapticd/<side>/
  // mirrors are under rt/hapticd/*.
  for (const char* side : {"left", "right"}) {
    for (const char* t : {"glove_raw", "hand_state", "force_command", "contacts"}) {
      const std::string topic = std::string("<topic>hapticd/") + side + "/" + t + "</topic>";
      EXPECT_NE(d.find(topic), std::string::npos) << topic << "\n" << d;
    }
  }
  EXPECT_NE(d.find("<topic>rt/hapticd/*</topic>"), std::string::npos) << d;
}

TEST_F(Keystore, BadInputIsRefusedAndChangesNothing) {
  // An existing, non-empty folder.
  auto r = run_tool("hapticd-keystore", {"create", ks_});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(ks_ + ": exists and is not empty"), std::string::npos) << r.err;
  // A file where the folder should be.
  const std::string file = dir_.write("plain", "x");
  r = run_tool("hapticd-keystore", {"create", file});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("exists and is not a folder"), std::string::npos) << r.err;
  // An unknown role, a missing role: usage errors.
  r = run_tool("hapticd-keystore", {"enclave", ks_, "/hapticd/x", "--role", "admin"});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("admin"), std::string::npos) << r.err;
  r = run_tool("hapticd-keystore", {"enclave", ks_, "/hapticd/x"});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_FALSE(fs::exists(ks_ + "/enclaves/hapticd/x"));
  // Bad enclave names.
  for (const char* name : {"hapticd/x", "/", "/a//b", "/a/", "/a/../b", "/a b"}) {
    r = run_tool("hapticd-keystore", {"enclave", ks_, name, "--role", "viewer"});
    EXPECT_EQ(r.exit_code, 1) << name;
    EXPECT_NE(r.err.find(std::string("enclave name '") + name + "'"), std::string::npos) << r.err;
  }
  // Not a keystore.
  r = run_tool("hapticd-keystore",
               {"enclave", (dir_.path() / "none").string(), "/hapticd/x", "--role", "viewer"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("not a keystore"), std::string::npos) << r.err;
  // An enclave that exists already keeps its files.
  r = run_tool("hapticd-keystore", {"enclave", ks_, "/hapticd/v", "--role", "viewer"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string cert = read_file(ks_ + "/enclaves/hapticd/v/cert.pem");
  r = run_tool("hapticd-keystore", {"enclave", ks_, "/hapticd/v", "--role", "operator"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("exists already"), std::string::npos) << r.err;
  EXPECT_EQ(read_file(ks_ + "/enclaves/hapticd/v/cert.pem"), cert);
  EXPECT_EQ(read_file(ks_ + "/enclaves/hapticd/v/permissions.xml").find("hapticd/command"),
            std::string::npos);
  // Out-of-range validity.
  r = run_tool("hapticd-keystore",
               {"enclave", ks_, "/hapticd/w", "--role", "viewer", "--days", "0"});
  EXPECT_EQ(r.exit_code, 2) << r.err;
}

}  // namespace
}  // namespace hapticd::test
