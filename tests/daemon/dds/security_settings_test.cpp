// The security settings without DDS traffic: ROS_SECURITY_* resolution, the enclave's files, and
// the network-exposure check the daemon refuses to start on with security off.
#include <gtest/gtest.h>

#include <map>
#include <string>

#include "daemon_process.hpp"
#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/security.hpp"

namespace hapticd::daemon::dds {
namespace {

auto env_of(std::map<std::string, std::string> vars) {
  return [vars = std::move(vars)](const char* n) -> const char* {
    const auto it = vars.find(n);
    return it == vars.end() ? nullptr : it->second.c_str();
  };
}

TEST(SecuritySettings, ModeParsing) {
  EXPECT_EQ(parse_security_mode("off"), SecurityMode::off);
  EXPECT_EQ(parse_security_mode("enforce"), SecurityMode::enforce);
  EXPECT_THROW((void)parse_security_mode("Enforce"), DdsError);
}

TEST(SecuritySettings, NoOptionNoVariableIsOff) {
  EXPECT_EQ(security_for_tool("", "", "/hapticd/operator", env_of({})).mode, SecurityMode::off);
  EXPECT_EQ(security_for_tool("", "", "/x", env_of({{"ROS_SECURITY_ENABLE", "false"}})).mode,
            SecurityMode::off);
}

TEST(SecuritySettings, KeystoreOptionEnforcesWithTheToolsEnclave) {
  const auto c = security_for_tool("/ks", "", "/hapticd/operator", env_of({}));
  EXPECT_EQ(c.mode, SecurityMode::enforce);
  EXPECT_EQ(c.keystore, "/ks");
  EXPECT_EQ(c.enclave, "/hapticd/operator");
}

TEST(SecuritySettings, BadVariablesAreErrorsNamingThem) {
  try {
    (void)security_for_tool("", "", "/x", env_of({{"ROS_SECURITY_ENABLE", "yes"}}));
    FAIL();
  } catch (const DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("ROS_SECURITY_ENABLE = 'yes'"), std::string::npos);
  }
  try {
    (void)security_for_tool(
        "", "", "/x",
        env_of({{"ROS_SECURITY_ENABLE", "true"}, {"ROS_SECURITY_STRATEGY", "Strict"}}));
    FAIL();
  } catch (const DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("ROS_SECURITY_STRATEGY = 'Strict'"), std::string::npos);
  }
}

TEST(SecuritySettings, EnforceStrategyRefusesAMissingEnclavePermissiveRunsWithout) {
  const auto vars = std::map<std::string, std::string>{{"ROS_SECURITY_ENABLE", "true"},
                                                       {"ROS_SECURITY_KEYSTORE", "/nonexistent"}};
  auto enforce = vars;
  enforce["ROS_SECURITY_STRATEGY"] = "Enforce";
  try {
    (void)security_for_tool("", "", "/hapticd/viewer", env_of(enforce));
    FAIL();
  } catch (const DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/enclaves/hapticd/viewer/"),
              std::string::npos)
        << e.what();
  }
  EXPECT_EQ(security_for_tool("", "", "/hapticd/viewer", env_of(vars)).mode, SecurityMode::off);
}

TEST(SecuritySettings, AParticipantWithAMissingEnclaveFileIsNotCreated) {
  ParticipantConfig pc;
  pc.domain_id = 0;
  pc.security = {SecurityMode::enforce, "/nonexistent-keystore", "/hapticd/daemon"};
  try {
    const Participant p(pc);
    FAIL();
  } catch (const DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("identity_ca.cert.pem"), std::string::npos) << e.what();
  }
}

TEST(NetworkExposure, TheShippedLoopbackConfigIsLoopbackOnly) {
  EXPECT_EQ(network_exposure(HAPTICD_CONFIG_DIR "/dds/cyclonedds-loopback.xml"), "");
  EXPECT_EQ(network_exposure("", env_of({{"CYCLONEDDS_URI", "file://" HAPTICD_CONFIG_DIR
                                                            "/dds/cyclonedds-loopback.xml"}})),
            "");
}

TEST(NetworkExposure, TheShippedWorkstationConfigIsANamedNetworkInterface) {
  const auto r = network_exposure(HAPTICD_CONFIG_DIR "/dds/cyclonedds-workstation.xml");
  EXPECT_NE(r.find("interface 'eth0' is not a loopback interface"), std::string::npos) << r;
}

TEST(NetworkExposure, NoConfigOrNoInterfaceOrANonLoopbackOneIsExposed) {
  EXPECT_NE(network_exposure("", env_of({})).find("Cyclone picks a network interface itself"),
            std::string::npos);
  EXPECT_NE(network_exposure("<CycloneDDS><Domain><General><AllowMulticast>false</AllowMulticast>"
                             "</General></Domain></CycloneDDS>")
                .find("names no network interface"),
            std::string::npos);
  EXPECT_NE(network_exposure("<CycloneDDS><Domain><General><Interfaces><NetworkInterface "
                             "address=\"192.0.2.7\"/></Interfaces></General></Domain></CycloneDDS>")
                .find("'192.0.2.7' is not a loopback address"),
            std::string::npos);
  EXPECT_NE(
      network_exposure("<CycloneDDS><Domain><General><Interfaces><NetworkInterface "
                       "autodetermine=\"true\"/></Interfaces></General></Domain></CycloneDDS>")
          .find("autodetermined"),
      std::string::npos);
  EXPECT_EQ(
      network_exposure("<CycloneDDS><Domain><General><Interfaces><NetworkInterface "
                       "address=\"127.0.0.1\"/></Interfaces></General></Domain></CycloneDDS>"),
      "");
  // A comment naming an interface is not an interface.
  EXPECT_NE(network_exposure("<!-- <NetworkInterface name=\"lo\"/> --><CycloneDDS/>")
                .find("names no network interface"),
            std::string::npos);
  EXPECT_NE(network_exposure("/nonexistent.xml").find("cannot be read"), std::string::npos);
  // Cyclone's older element: a list, each item trimmed.
  EXPECT_EQ(network_exposure("<CycloneDDS><Domain><General><NetworkInterfaceAddress> lo "
                             "</NetworkInterfaceAddress></General></Domain></CycloneDDS>"),
            "");
  EXPECT_NE(network_exposure("<CycloneDDS><Domain><General><NetworkInterfaceAddress>lo, eth9"
                             "</NetworkInterfaceAddress></General></Domain></CycloneDDS>")
                .find("interface 'eth9' is not a loopback interface"),
            std::string::npos);
}

}  // namespace
}  // namespace hapticd::daemon::dds
