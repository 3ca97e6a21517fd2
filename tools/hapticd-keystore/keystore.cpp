#include "keystore.hpp"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/rand.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>
#include <sys/stat.h>

#include <array>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <memory>
#include <sstream>

#include "hapticd/common/names.hpp"
#include "hapticd/common/text.hpp"

namespace hapticd::tools::keystore {

namespace fs = std::filesystem;

namespace {

// The DDS topics of hapticd (daemon/dds/include/hapticd/daemon/dds/topics.hpp). Patterns use
// DDS Security's fnmatch syntax; "hapticd/scene*" covers the scene topics. The RViz-facing topics
// outside rt/hapticd/ (the robot description and TF) are the ROS names, listed by name. A
// two-hand daemon's per-hand topics (dds::side_topic: hapticd/left/hand_state, ...; its
// rt/hapticd/left/... mirrors are under rt/hapticd/*) are granted by name too.
std::vector<std::string> with_sides(std::vector<std::string> topics,
                                    const std::vector<std::string>& per_hand) {
  for (const char* side : {"left", "right"}) {
    for (const auto& t : per_hand)
      topics.push_back("hapticd/" + std::string(side) + "/" + t);
  }
  return topics;
}
const std::vector<std::string> kDaemonPublishes = with_sides(
    {"hapticd/glove_raw", "hapticd/hand_state", "hapticd/force_command", "hapticd/contacts",
     "hapticd/diagnostics", "hapticd/status", "hapticd/fault", "hapticd/scene*",
     "hapticd/command/reply", "rt/hapticd/*", "rt/robot_description", "rt/tf", "rt/tf_static"},
    {"glove_raw", "hand_state", "force_command", "contacts"});
const std::vector<std::string> kViewerReads =
    with_sides({"hapticd/hand_state", "hapticd/force_command", "hapticd/contacts", "hapticd/scene*",
                "hapticd/status", "hapticd/diagnostics", "rt/hapticd/*", "rt/robot_description",
                "rt/tf", "rt/tf_static"},
               {"hand_state", "force_command", "contacts"});
const std::vector<std::string> kEverything = {"hapticd/*", "rt/hapticd/*", "rt/robot_description",
                                              "rt/tf", "rt/tf_static"};

std::string openssl_error() {
  std::string out;
  while (const unsigned long e = ERR_get_error()) {
    char buf[256];
    ERR_error_string_n(e, buf, sizeof buf);
    if (!out.empty()) out += "; ";
    out += buf;
  }
  return out.empty() ? "unknown OpenSSL error" : out;
}

[[noreturn]] void fail_openssl(const std::string& what) {
  throw KeystoreError("hapticd-keystore: " + what + ": " + openssl_error());
}

template <class T, void (*F)(T*)>
struct Deleter {
  void operator()(T* p) const noexcept { F(p); }
};
using Key = std::unique_ptr<EVP_PKEY, Deleter<EVP_PKEY, EVP_PKEY_free>>;
using Cert = std::unique_ptr<X509, Deleter<X509, X509_free>>;
using Bio = std::unique_ptr<BIO, Deleter<BIO, BIO_free_all>>;
using Pkcs7 = std::unique_ptr<PKCS7, Deleter<PKCS7, PKCS7_free>>;

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw KeystoreError("hapticd-keystore: " + path.string() + ": cannot be read");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Writes `text` to `path` (which must not exist) with `mode`; throws naming the path.
void write_new(const fs::path& path, const std::string& text, mode_t mode = 0644) {
  std::FILE* f = std::fopen(path.c_str(), "wx");
  if (f == nullptr)
    throw KeystoreError("hapticd-keystore: " + path.string() + ": cannot be created");
  ::chmod(path.c_str(), mode);
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  if (std::fclose(f) != 0 || !ok) {
    throw KeystoreError("hapticd-keystore: " + path.string() + ": write failed");
  }
}

std::string bio_text(BIO* bio) {
  char* data = nullptr;
  const long n = BIO_get_mem_data(bio, &data);
  return std::string(data, static_cast<std::size_t>(n));
}

Key new_p256_key() {
  Key key(EVP_EC_gen("P-256"));
  if (!key) fail_openssl("generate an EC P-256 key");
  return key;
}

std::string key_pem(EVP_PKEY* key) {
  Bio bio(BIO_new(BIO_s_mem()));
  if (!bio || PEM_write_bio_PrivateKey(bio.get(), key, nullptr, nullptr, 0, nullptr, nullptr) != 1)
    fail_openssl("write a private key");
  return bio_text(bio.get());
}

std::string cert_pem(X509* cert) {
  Bio bio(BIO_new(BIO_s_mem()));
  if (!bio || PEM_write_bio_X509(bio.get(), cert) != 1) fail_openssl("write a certificate");
  return bio_text(bio.get());
}

// The PEM object in the file at `path`, read by `read` (a PEM_read_bio_* function) into its
// owner `Owned`; `what` names it in the error.
template <class Owned, class Read>
Owned load_pem(const fs::path& path, Read read, const std::string& what) {
  const std::string text = read_text(path);
  Bio bio(BIO_new_mem_buf(text.data(), static_cast<int>(text.size())));
  Owned o(read(bio.get(), nullptr, nullptr, nullptr));
  if (!o) fail_openssl("read " + what + " " + path.string());
  return o;
}

Key load_key(const fs::path& path) {
  return load_pem<Key>(path, PEM_read_bio_PrivateKey, "the private key");
}

Cert load_cert(const fs::path& path) {
  return load_pem<Cert>(path, PEM_read_bio_X509, "the certificate");
}

void add_extension(X509* cert, X509* issuer, int nid, const char* value) {
  X509V3_CTX ctx;
  X509V3_set_ctx_nodb(&ctx);
  X509V3_set_ctx(&ctx, issuer, cert, nullptr, nullptr, 0);
  X509_EXTENSION* ext = X509V3_EXT_conf_nid(nullptr, &ctx, nid, value);
  if (ext == nullptr) fail_openssl(std::string("certificate extension ") + value);
  const int ok = X509_add_ext(cert, ext, -1);
  X509_EXTENSION_free(ext);
  if (ok != 1) fail_openssl(std::string("add certificate extension ") + value);
}

// A certificate for `key` with subject CN=`common_name`, signed by issuer/issuer_key (itself
// when issuer is null: the CA).
Cert make_cert(EVP_PKEY* key, const std::string& common_name, int valid_days, X509* issuer,
               EVP_PKEY* issuer_key) {
  Cert cert(X509_new());
  if (!cert) fail_openssl("new certificate");
  unsigned char serial[8];
  if (RAND_bytes(serial, sizeof serial) != 1) fail_openssl("random serial number");
  serial[0] &= 0x7f;  // positive
  BIGNUM* bn = BN_bin2bn(serial, sizeof serial, nullptr);
  const bool serial_ok = bn != nullptr && BN_to_ASN1_INTEGER(bn, X509_get_serialNumber(cert.get()));
  BN_free(bn);
  if (!serial_ok || X509_set_version(cert.get(), 2) != 1 ||
      X509_gmtime_adj(X509_getm_notBefore(cert.get()), 0) == nullptr ||
      X509_time_adj_ex(X509_getm_notAfter(cert.get()), valid_days, 0, nullptr) == nullptr ||
      X509_set_pubkey(cert.get(), key) != 1) {
    fail_openssl("fill certificate CN=" + common_name);
  }
  X509_NAME* subject = X509_get_subject_name(cert.get());
  if (X509_NAME_add_entry_by_txt(subject, "CN", MBSTRING_UTF8,
                                 reinterpret_cast<const unsigned char*>(common_name.c_str()), -1,
                                 -1, 0) != 1) {
    fail_openssl("subject CN=" + common_name);
  }
  X509* signer = issuer != nullptr ? issuer : cert.get();
  if (X509_set_issuer_name(cert.get(), X509_get_subject_name(signer)) != 1)
    fail_openssl("issuer of CN=" + common_name);
  if (issuer == nullptr) {
    add_extension(cert.get(), signer, NID_basic_constraints, "critical,CA:TRUE");
    add_extension(cert.get(), signer, NID_key_usage,
                  "critical,keyCertSign,cRLSign,digitalSignature");
  } else {
    add_extension(cert.get(), signer, NID_basic_constraints, "critical,CA:FALSE");
    add_extension(cert.get(), signer, NID_key_usage, "critical,digitalSignature,keyAgreement");
  }
  add_extension(cert.get(), signer, NID_subject_key_identifier, "hash");
  if (X509_sign(cert.get(), issuer_key != nullptr ? issuer_key : key, EVP_sha256()) == 0)
    fail_openssl("sign certificate CN=" + common_name);
  return cert;
}

// S/MIME, PKCS#7 detached, text, SHA-256: what `openssl smime -sign -text` writes and what
// Cyclone's access-control plugin reads.
std::string smime_sign(const std::string& document, X509* signer, EVP_PKEY* key) {
  Bio in(BIO_new_mem_buf(document.data(), static_cast<int>(document.size())));
  const int flags = PKCS7_DETACHED | PKCS7_TEXT | PKCS7_STREAM;
  Pkcs7 p7(PKCS7_sign(signer, key, nullptr, in.get(), flags));
  if (!p7) fail_openssl("sign a document");
  Bio out(BIO_new(BIO_s_mem()));
  if (!out || SMIME_write_PKCS7(out.get(), p7.get(), in.get(), flags) != 1)
    fail_openssl("write a signed document");
  return bio_text(out.get());
}

std::string utc_stamp(std::time_t t) {
  return common::utc_text(t, common::UtcStyle::kIso8601NoZone);
}

void check_days(int days, const char* what) {
  if (days < 1 || days > 36500) {
    throw KeystoreError(std::string("hapticd-keystore: ") + what + " = " + std::to_string(days) +
                        ": out of range 1..36500");
  }
}

void symlink_to(const fs::path& target_abs, const fs::path& link) {
  std::error_code ec;
  fs::create_symlink(target_abs.lexically_relative(link.parent_path()), link, ec);
  if (ec) throw KeystoreError("hapticd-keystore: link " + link.string() + ": " + ec.message());
}

void make_dir(const fs::path& dir, fs::perms perms = fs::perms::owner_all | fs::perms::group_read |
                                                     fs::perms::group_exec |
                                                     fs::perms::others_read |
                                                     fs::perms::others_exec) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw KeystoreError("hapticd-keystore: " + dir.string() + ": " + ec.message());
  fs::permissions(dir, perms, ec);
}

void append_topics(std::ostringstream& x, const char* element, const std::vector<std::string>& t) {
  if (t.empty()) return;
  x << "        <" << element << ">\n          <topics>\n";
  for (const auto& topic : t)
    x << "            <topic>" << topic << "</topic>\n";
  x << "          </topics>\n        </" << element << ">\n";
}

constexpr const char* kDomains =
    "<domains>\n          <id_range>\n            <min>0</min>\n            <max>230</max>\n"
    "          </id_range>\n        </domains>";

// Each role's name, written into enclaves and read from --role.
constexpr std::array<common::Named<Role>, 4> kRoleNames{{
    {Role::daemon, "daemon"},
    {Role::op, "operator"},
    {Role::viewer, "viewer"},
    {Role::recorder, "recorder"},
}};
static_assert(common::names_each(kRoleNames, Role::recorder));

}  // namespace

Role parse_role(std::string_view name) {
  if (const auto r = common::from_name(kRoleNames, name)) return *r;
  throw KeystoreError("hapticd-keystore: role '" + std::string(name) +
                      "': unknown (daemon, operator, viewer or recorder)");
}

std::string_view role_name(Role role) {
  return common::name_of(kRoleNames, role, "?");
}

Grant grant_for(Role role) {
  switch (role) {
    case Role::daemon:
      return {kDaemonPublishes, {"hapticd/command/request"}};
    case Role::op:
      return {{"hapticd/command/request"}, kEverything};
    case Role::viewer:
      return {{}, kViewerReads};
    case Role::recorder:
      return {{}, kEverything};
  }
  return {};
}

Protection parse_protection(std::string_view name) {
  if (name == "encrypt") return Protection::encrypt;
  if (name == "sign") return Protection::sign;
  if (name == "none") return Protection::none;
  throw KeystoreError("hapticd-keystore: protection '" + std::string(name) +
                      "': unknown (encrypt, sign or none)");
}

// Index-ordered like Protection (encrypt, sign, none): the names the governance document uses.
constexpr std::array<std::string_view, 3> kProtectionNames = {"ENCRYPT", "SIGN", "NONE"};
static_assert(kProtectionNames.size() == static_cast<std::size_t>(Protection::none) + 1);

std::string_view protection_name(Protection p) {
  return common::name_at(kProtectionNames, p, "?");
}

std::string governance_xml(const CreateOptions& options) {
  const std::string_view data = protection_name(options.data);
  std::ostringstream x;
  x << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
       "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
       "xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/"
       "omg_shared_ca_governance.xsd\">\n"
       "  <domain_access_rules>\n"
       "    <domain_rule>\n"
       "      "
    << kDomains
    << "\n"
       "      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>\n"
       "      <enable_join_access_control>true</enable_join_access_control>\n"
       "      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>\n"
       "      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>\n"
       "      <rtps_protection_kind>SIGN</rtps_protection_kind>\n"
       "      <topic_access_rules>\n"
       "        <topic_rule>\n"
       "          <topic_expression>*</topic_expression>\n"
       "          <enable_discovery_protection>true</enable_discovery_protection>\n"
       "          <enable_liveliness_protection>true</enable_liveliness_protection>\n"
       "          <enable_read_access_control>true</enable_read_access_control>\n"
       "          <enable_write_access_control>true</enable_write_access_control>\n"
       "          <metadata_protection_kind>"
    << data
    << "</metadata_protection_kind>\n"
       "          <data_protection_kind>"
    << data
    << "</data_protection_kind>\n"
       "        </topic_rule>\n"
       "      </topic_access_rules>\n"
       "    </domain_rule>\n"
       "  </domain_access_rules>\n"
       "</dds>\n";
  return x.str();
}

std::string permissions_xml(std::string_view enclave, Role role, int valid_days) {
  const std::time_t now = std::time(nullptr);
  const Grant g = grant_for(role);
  std::ostringstream x;
  x << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
       "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
       "xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/"
       "omg_shared_ca_permissions.xsd\">\n"
       "  <permissions>\n"
       "    <grant name=\""
    << enclave
    << "\">\n"
       "      <subject_name>CN="
    << enclave
    << "</subject_name>\n"
       "      <validity>\n"
       "        <not_before>"
    << utc_stamp(now - 60)
    << "</not_before>\n"
       "        <not_after>"
    << utc_stamp(now + static_cast<std::time_t>(valid_days) * 86400)
    << "</not_after>\n"
       "      </validity>\n"
       "      <allow_rule>\n"
       "        "
    << kDomains << "\n";
  append_topics(x, "publish", g.publish);
  append_topics(x, "subscribe", g.subscribe);
  x << "      </allow_rule>\n"
       "      <default>DENY</default>\n"
       "    </grant>\n"
       "  </permissions>\n"
       "</dds>\n";
  return x.str();
}

void create(const fs::path& dir, const CreateOptions& options) {
  check_days(options.valid_days, "--days");
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec)) {
      throw KeystoreError("hapticd-keystore: " + dir.string() + ": exists and is not a folder");
    }
    if (!fs::is_empty(dir, ec)) {
      throw KeystoreError("hapticd-keystore: " + dir.string() +
                          ": exists and is not empty (a keystore is created only in a new or "
                          "empty folder; nothing was changed)");
    }
  }
  const fs::path root = fs::absolute(dir);
  make_dir(root / "public");
  make_dir(root / "private", fs::perms::owner_all);
  make_dir(root / "enclaves");

  const Key ca_key = new_p256_key();
  const Cert ca =
      make_cert(ca_key.get(), "hapticd keystore CA", options.valid_days, nullptr, nullptr);
  write_new(root / "private" / "ca.key.pem", key_pem(ca_key.get()), 0600);
  write_new(root / "public" / "ca.cert.pem", cert_pem(ca.get()));
  for (const char* role : {"identity_ca", "permissions_ca"}) {
    symlink_to(root / "public" / "ca.cert.pem",
               root / "public" / (std::string(role) + ".cert.pem"));
    symlink_to(root / "private" / "ca.key.pem",
               root / "private" / (std::string(role) + ".key.pem"));
  }
  const std::string governance = governance_xml(options);
  write_new(root / "enclaves" / "governance.xml", governance);
  write_new(root / "enclaves" / "governance.p7s", smime_sign(governance, ca.get(), ca_key.get()));
}

void add_enclave(const fs::path& dir, std::string_view name, const EnclaveOptions& options) {
  check_days(options.valid_days, "--days");
  const fs::path root = fs::absolute(dir);
  std::error_code ec;
  for (const char* needed :
       {"public/permissions_ca.cert.pem", "private/permissions_ca.key.pem",
        "public/identity_ca.cert.pem", "private/identity_ca.key.pem", "enclaves/governance.p7s"}) {
    if (!fs::is_regular_file(root / needed, ec)) {
      throw KeystoreError("hapticd-keystore: " + dir.string() + ": not a keystore (no " + needed +
                          "; make one with 'hapticd-keystore create DIR')");
    }
  }
  // The enclave path: "/a/b", parts of [A-Za-z0-9_], as ROS 2 names enclaves.
  bool valid = name.size() >= 2 && name.size() <= 200 && name.front() == '/' && name.back() != '/';
  for (std::size_t i = 0; valid && i < name.size(); ++i) {
    const char c = name[i];
    const bool part =
        (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
    valid = part || (c == '/' && i + 1 < name.size() && name[i + 1] != '/');
  }
  if (!valid) {
    throw KeystoreError("hapticd-keystore: enclave name '" + std::string(name) +
                        "': must be a path like /hapticd/viewer ('/'-separated parts of letters, "
                        "digits and '_')");
  }
  const fs::path enclave = root / "enclaves" / fs::path(std::string(name.substr(1)));
  if (fs::exists(enclave, ec)) {
    throw KeystoreError("hapticd-keystore: enclave " + std::string(name) + ": " + enclave.string() +
                        " exists already (nothing was changed)");
  }
  const Key ca_key = load_key(root / "private" / "identity_ca.key.pem");
  const Cert ca = load_cert(root / "public" / "identity_ca.cert.pem");
  const Key perm_key = load_key(root / "private" / "permissions_ca.key.pem");
  const Cert perm_ca = load_cert(root / "public" / "permissions_ca.cert.pem");

  const Key key = new_p256_key();
  const Cert cert =
      make_cert(key.get(), std::string(name), options.valid_days, ca.get(), ca_key.get());
  const std::string permissions = permissions_xml(name, options.role, options.valid_days);
  const std::string signed_permissions = smime_sign(permissions, perm_ca.get(), perm_key.get());

  make_dir(enclave, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec);
  write_new(enclave / "key.pem", key_pem(key.get()), 0600);
  write_new(enclave / "cert.pem", cert_pem(cert.get()));
  write_new(enclave / "permissions.xml", permissions);
  write_new(enclave / "permissions.p7s", signed_permissions);
  symlink_to(root / "public" / "identity_ca.cert.pem", enclave / "identity_ca.cert.pem");
  symlink_to(root / "public" / "permissions_ca.cert.pem", enclave / "permissions_ca.cert.pem");
  symlink_to(root / "enclaves" / "governance.p7s", enclave / "governance.p7s");
}

}  // namespace hapticd::tools::keystore
