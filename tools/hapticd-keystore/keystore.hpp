// An SROS2-compatible DDS Security keystore for hapticd (docs/SECURITY.md): one CA (EC P-256)
// that is both the identity and the permissions CA, a governance document signed by it, and one
// enclave per participant identity with its certificate, key and role-derived permissions.
// Everything is made through OpenSSL's libcrypto. Errors throw KeystoreError naming the file or
// the value at fault.
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace hapticd::tools::keystore {

class KeystoreError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// What a participant of a role may publish and subscribe (DDS topic names, fnmatch patterns).
enum class Role { daemon, op, viewer, recorder };

/// "daemon", "operator", "viewer", "recorder"; throws KeystoreError on anything else.
Role parse_role(std::string_view name);
std::string_view role_name(Role role);

struct Grant {
  std::vector<std::string> publish;
  std::vector<std::string> subscribe;
};
/// The topics of a role (default deny: anything not listed is refused).
Grant grant_for(Role role);

/// How the governance protects discovery, liveliness, RTPS messages and topic data.
enum class Protection { encrypt, sign, none };
Protection parse_protection(std::string_view name);
std::string_view protection_name(Protection p);  ///< "ENCRYPT", "SIGN", "NONE"

struct CreateOptions {
  Protection data = Protection::encrypt;  ///< topic data and metadata
  int valid_days = 3650;                  ///< the CA certificate
};

/// Creates a keystore in `dir`, which must not exist or be an empty folder.
void create(const std::filesystem::path& dir, const CreateOptions& options = {});

struct EnclaveOptions {
  Role role = Role::viewer;
  int valid_days = 3650;  ///< the certificate and the permissions' validity
};

/// Adds enclave `name` ("/hapticd/viewer": '/'-separated, each part [A-Za-z0-9_]+) to the
/// keystore in `dir`: enclaves/<name>/{cert,key,permissions}.pem/xml/p7s and the SROS2 links.
/// Refuses an enclave that exists already.
void add_enclave(const std::filesystem::path& dir, std::string_view name,
                 const EnclaveOptions& options);

/// The governance and permissions documents as written (exposed for tests and docs).
std::string governance_xml(const CreateOptions& options);
std::string permissions_xml(std::string_view enclave, Role role, int valid_days);

}  // namespace hapticd::tools::keystore
