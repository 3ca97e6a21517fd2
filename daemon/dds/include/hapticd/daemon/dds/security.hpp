// DDS Security settings of a participant (docs/SECURITY.md): the one place that turns a keystore
// and an enclave (SROS2 layout, made by hapticd-keystore) into Cyclone's dds.sec.* QoS properties.
// Cyclone's authentication, access-control and cryptography plugins ship with Debian's
// libddsc0debian and load by their default names.
#pragma once

#include <dds/dds.h>

#include <functional>
#include <string>
#include <string_view>

namespace hapticd::daemon::dds {

enum class SecurityMode { off, enforce };

/// "off" or "enforce"; throws DdsError naming the value otherwise.
SecurityMode parse_security_mode(std::string_view text);
std::string_view security_mode_name(SecurityMode mode);

struct SecurityConfig {
  SecurityMode mode = SecurityMode::off;
  /// The keystore folder (public/, private/, enclaves/).
  std::string keystore;
  /// The enclave path inside it, "/hapticd/daemon": the files are in keystore/enclaves/<enclave>.
  std::string enclave;
};

/// The files an enclave's participant needs, as absolute paths.
struct EnclaveFiles {
  std::string identity_ca;
  std::string certificate;
  std::string private_key;
  std::string permissions_ca;
  std::string governance;
  std::string permissions;
};

/// The enclave's files; throws DdsError naming the keystore, enclave and the file missing.
EnclaveFiles enclave_files(const SecurityConfig& config);

/// Adds the dds.sec.* properties of `config` to `qos`: nothing when off; when enforced, the three
/// plugins and the enclave's files (enclave_files: throws when one is missing).
void apply_security(dds_qos_t* qos, const SecurityConfig& config);

/// What a tool runs with: its --keystore/--enclave options, else ROS 2's variables
/// (ROS_SECURITY_KEYSTORE, ROS_SECURITY_ENCLAVE_OVERRIDE, ROS_SECURITY_ENABLE=true,
/// ROS_SECURITY_STRATEGY=Enforce|Permissive). A --keystore given enforces security. With
/// ROS_SECURITY_ENABLE=true and no --keystore: Enforce refuses an incomplete enclave (throws),
/// Permissive (ROS's default) runs without security when the enclave's files are not all there.
/// `default_enclave` is the tool's own enclave ("/hapticd/operator"). `getenv` is replaceable
/// for tests.
SecurityConfig security_for_tool(
    const std::string& keystore_option, const std::string& enclave_option,
    std::string_view default_enclave,
    const std::function<const char*(const char*)>& getenv = [](const char* n) {
      return std::getenv(n);
    });

/// Whether a Cyclone configuration may put DDS on a network beyond this host: "" when every
/// network interface it names is a loopback one (by name, IFF_LOOPBACK, or a 127.0.0.0/8 or ::1
/// address), else the reason ("interface 'eth0' is not a loopback interface", "names no network
/// interface: Cyclone picks one itself"). `setting` as ParticipantConfig::config (a file path, a
/// file:// URI, inline XML); empty = CYCLONEDDS_URI (comma-separated, as Cyclone reads it).
std::string network_exposure(
    const std::string& setting, const std::function<const char*(const char*)>& getenv =
                                    [](const char* n) { return std::getenv(n); });

/// True when `name` is a loopback interface of this host (getifaddrs: IFF_LOOPBACK).
bool is_loopback_interface(const std::string& name);

}  // namespace hapticd::daemon::dds
