// The DDS Security options every DDS tool takes (docs/SECURITY.md): --keystore DIR and
// --enclave PATH, or ROS 2's ROS_SECURITY_KEYSTORE / ROS_SECURITY_ENCLAVE_OVERRIDE /
// ROS_SECURITY_ENABLE / ROS_SECURITY_STRATEGY. Header-only: a tool that includes it links
// hapticd::daemon_dds (tools_common itself does not depend on DDS).
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/security.hpp"
#include "hapticd/tools/cli.hpp"

namespace hapticd::tools {

struct DdsSecurityOptions {
  std::string keystore;
  std::string enclave;
  std::string default_enclave;  ///< the tool's own enclave, e.g. "/hapticd/operator"
};

/// Adds --keystore and --enclave to `app`.
inline void add_dds_security_options(CLI::App& app, DdsSecurityOptions& o) {
  app.add_option("--keystore", o.keystore,
                 "DDS Security keystore (hapticd-keystore; default: $ROS_SECURITY_KEYSTORE when "
                 "ROS_SECURITY_ENABLE=true); given, security is enforced");
  app.add_option("--enclave", o.enclave,
                 "enclave in the keystore (default: $ROS_SECURITY_ENCLAVE_OVERRIDE, else " +
                     o.default_enclave + ")");
}

/// The participant settings of a tool: domain, Cyclone config, name and its security (throws
/// DdsError on a bad ROS_SECURITY_* value or, when enforced, a missing enclave file).
inline daemon::dds::ParticipantConfig tool_participant(std::uint32_t domain,
                                                       const std::string& dds_config,
                                                       std::string name,
                                                       const DdsSecurityOptions& o) {
  daemon::dds::ParticipantConfig pc;
  pc.domain_id = domain;
  pc.config = dds_config;
  pc.name = std::move(name);
  pc.security = daemon::dds::security_for_tool(o.keystore, o.enclave, o.default_enclave);
  return pc;
}

/// The DDS options of a tool that takes the domain as --domain (add_domain_option; unset: domain
/// 0) with the security options (hapticd-record, -replay).
struct DdsToolOptions {
  /// `default_enclave`: the tool's own (DdsSecurityOptions::default_enclave).
  explicit DdsToolOptions(std::string default_enclave)
      : security{"", "", std::move(default_enclave)} {}

  std::optional<std::uint32_t> domain;
  DdsSecurityOptions security;
};

/// Adds --domain, --keystore and --enclave to `app`.
inline void add_dds_tool_options(CLI::App& app, DdsToolOptions& o) {
  add_domain_option(app, o.domain);
  add_dds_security_options(app, o.security);
}

/// tool_participant for a tool's DdsToolOptions.
inline daemon::dds::ParticipantConfig tool_participant(const DdsToolOptions& o,
                                                       const std::string& dds_config,
                                                       std::string name) {
  return tool_participant(o.domain.value_or(0), dds_config, std::move(name), o.security);
}

}  // namespace hapticd::tools
