// The shipped workstation Cyclone config (config/dds/cyclonedds-workstation.xml) edited for one end
// of a tests/support/netns.hpp pair, as a site edits its two marked places: the interface (that
// end's veth or tun device) and the unicast peers (both ends' addresses).
#pragma once

#include <stdexcept>
#include <string>

#include "netns.hpp"
#include "test_files.hpp"

namespace hapticd::test {

/// The edited XML; throws NetnsError when the shipped file lost its marked lines.
inline std::string workstation_config_for(const NetnsSide& self, const std::string& peer) {
  const std::string path = HAPTICD_CONFIG_DIR "/dds/cyclonedds-workstation.xml";
  std::string xml = read_file(path);
  const std::string iface = "<NetworkInterface name=\"eth0\" />";
  const std::string local = "<Peer Address=\"127.0.0.1\" />";
  const auto i = xml.find(iface);
  const auto p = xml.find(local);
  if (i == std::string::npos || p == std::string::npos) {
    throw NetnsError(path + ": no longer has the marked interface '" + iface + "' and peer '" +
                     local + "'");
  }
  xml.replace(p, local.size(),
              "<Peer Address=\"" + self.address + "\" /><Peer Address=\"" + peer + "\" />");
  xml.replace(i, iface.size(), "<NetworkInterface name=\"" + self.ifname + "\" />");
  return xml;
}

}  // namespace hapticd::test
