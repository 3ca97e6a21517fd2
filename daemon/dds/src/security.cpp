#include "hapticd/daemon/dds/security.hpp"

#include <arpa/inet.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <unistd.h>

#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "hapticd/common/text.hpp"
#include "hapticd/daemon/dds/entity.hpp"

namespace hapticd::daemon::dds {

namespace fs = std::filesystem;

SecurityMode parse_security_mode(std::string_view text) {
  if (text == "off") return SecurityMode::off;
  if (text == "enforce") return SecurityMode::enforce;
  throw DdsError("dds: security = '" + std::string(text) + "': expected off or enforce");
}

std::string_view security_mode_name(SecurityMode mode) {
  return mode == SecurityMode::enforce ? "enforce" : "off";
}

EnclaveFiles enclave_files(const SecurityConfig& config) {
  if (config.keystore.empty() || config.enclave.empty()) {
    throw DdsError("dds: security = enforce needs a keystore and an enclave (keystore = '" +
                   config.keystore + "', enclave = '" + config.enclave +
                   "'; make them with hapticd-keystore, docs/SECURITY.md)");
  }
  if (config.enclave.front() != '/' || config.enclave.find("..") != std::string::npos) {
    throw DdsError("dds: enclave = '" + config.enclave +
                   "': expected an absolute enclave path such as /hapticd/daemon");
  }
  std::error_code ec;
  const fs::path keystore = fs::absolute(config.keystore, ec);
  const fs::path dir = keystore / "enclaves" / config.enclave.substr(1);
  auto file = [&](const char* name) {
    const fs::path p = dir / name;
    if (!fs::is_regular_file(p, ec) || ::access(p.c_str(), R_OK) != 0) {
      throw DdsError("dds: security enclave '" + config.enclave + "' in keystore '" +
                     config.keystore + "': " + p.string() +
                     ": missing or not readable (hapticd-keystore enclave KEYSTORE " +
                     config.enclave + " --role ROLE makes it)");
    }
    return p.string();
  };
  return {file("identity_ca.cert.pem"),    file("cert.pem"),       file("key.pem"),
          file("permissions_ca.cert.pem"), file("governance.p7s"), file("permissions.p7s")};
}

void apply_security(dds_qos_t* qos, const SecurityConfig& config) {
  if (config.mode == SecurityMode::off) return;
  const EnclaveFiles f = enclave_files(config);
  auto set = [qos](const char* name, const std::string& value) {
    dds_qset_prop(qos, name, value.c_str());
  };
  set("dds.sec.auth.library.path", "dds_security_auth");
  set("dds.sec.auth.library.init", "init_authentication");
  set("dds.sec.auth.library.finalize", "finalize_authentication");
  set("dds.sec.crypto.library.path", "dds_security_crypto");
  set("dds.sec.crypto.library.init", "init_crypto");
  set("dds.sec.crypto.library.finalize", "finalize_crypto");
  set("dds.sec.access.library.path", "dds_security_ac");
  set("dds.sec.access.library.init", "init_access_control");
  set("dds.sec.access.library.finalize", "finalize_access_control");
  set("dds.sec.auth.identity_ca", "file:" + f.identity_ca);
  set("dds.sec.auth.identity_certificate", "file:" + f.certificate);
  set("dds.sec.auth.private_key", "file:" + f.private_key);
  set("dds.sec.access.permissions_ca", "file:" + f.permissions_ca);
  set("dds.sec.access.governance", "file:" + f.governance);
  set("dds.sec.access.permissions", "file:" + f.permissions);
}

SecurityConfig security_for_tool(const std::string& keystore_option,
                                 const std::string& enclave_option,
                                 std::string_view default_enclave,
                                 const std::function<const char*(const char*)>& getenv) {
  auto env = [&](const char* name) {
    const char* v = getenv(name);
    return std::string(v == nullptr ? "" : v);
  };
  SecurityConfig c;
  c.enclave = !enclave_option.empty()                         ? enclave_option
              : !env("ROS_SECURITY_ENCLAVE_OVERRIDE").empty() ? env("ROS_SECURITY_ENCLAVE_OVERRIDE")
                                                              : std::string(default_enclave);
  if (!keystore_option.empty()) {
    c.mode = SecurityMode::enforce;
    c.keystore = keystore_option;
    return c;
  }
  const std::string enable = env("ROS_SECURITY_ENABLE");
  if (enable.empty() || enable == "false") return {};
  if (enable != "true") {
    throw DdsError("dds: ROS_SECURITY_ENABLE = '" + enable + "': expected true or false");
  }
  const std::string strategy = env("ROS_SECURITY_STRATEGY");
  if (!strategy.empty() && strategy != "Enforce" && strategy != "Permissive") {
    throw DdsError("dds: ROS_SECURITY_STRATEGY = '" + strategy +
                   "': expected Enforce or Permissive");
  }
  c.mode = SecurityMode::enforce;
  c.keystore = env("ROS_SECURITY_KEYSTORE");
  if (strategy == "Enforce") {
    (void)enclave_files(c);  // an incomplete enclave is an error here, not a silent downgrade
    return c;
  }
  try {
    (void)enclave_files(c);
  } catch (const DdsError& e) {
    // Permissive: no usable enclave, run without security as ROS 2 does, and say so.
    std::fprintf(stderr, "%s\nROS_SECURITY_STRATEGY is not Enforce: running WITHOUT DDS security\n",
                 e.what());
    return {};
  }
  return c;
}

bool is_loopback_interface(const std::string& name) {
  ifaddrs* list = nullptr;
  if (::getifaddrs(&list) != 0) return false;
  bool loopback = false;
  for (const ifaddrs* a = list; a != nullptr; a = a->ifa_next) {
    if (a->ifa_name != nullptr && name == a->ifa_name && (a->ifa_flags & IFF_LOOPBACK) != 0) {
      loopback = true;
    }
  }
  ::freeifaddrs(list);
  return loopback;
}

namespace {

bool is_loopback_address(const std::string& text) {
  in_addr v4{};
  if (::inet_pton(AF_INET, text.c_str(), &v4) == 1) return (ntohl(v4.s_addr) >> 24) == 127;
  in6_addr v6{};
  if (::inet_pton(AF_INET6, text.c_str(), &v6) == 1) return IN6_IS_ADDR_LOOPBACK(&v6);
  return false;
}

bool word_char(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_';
}

// The value of attribute `name` ("name = \"value\"") in an element's attribute text; "" if absent.
// Plain scanning, no std::regex (GCC 12's <regex> does not build warning-free at -O1 under ASan).
std::string attribute(const std::string& attrs, const std::string& name) {
  for (std::size_t at = attrs.find(name); at != std::string::npos; at = attrs.find(name, at + 1)) {
    if (at > 0 && word_char(attrs[at - 1])) continue;
    std::size_t k = at + name.size();
    if (k < attrs.size() && word_char(attrs[k])) continue;
    while (k < attrs.size() && std::isspace(static_cast<unsigned char>(attrs[k])) != 0)
      ++k;
    if (k >= attrs.size() || attrs[k] != '=') continue;
    ++k;
    while (k < attrs.size() && std::isspace(static_cast<unsigned char>(attrs[k])) != 0)
      ++k;
    if (k >= attrs.size() || attrs[k] != '"') continue;
    const std::size_t end = attrs.find('"', k + 1);
    if (end == std::string::npos) return {};
    return attrs.substr(k + 1, end - k - 1);
  }
  return {};
}

// `xml` without its <!-- comments --> (an unterminated one runs to the end).
std::string without_comments(const std::string& xml) {
  std::string out;
  std::size_t from = 0;
  for (std::size_t open = xml.find("<!--"); open != std::string::npos;
       open = xml.find("<!--", from)) {
    out.append(xml, from, open - from);
    const std::size_t close = xml.find("-->", open + 4);
    if (close == std::string::npos) return out;
    from = close + 3;
  }
  out.append(xml, from, std::string::npos);
  return out;
}

// What one XML document's interfaces expose ("" none beyond loopback).
std::string xml_exposure(const std::string& document, const std::string& where) {
  const std::string xml = without_comments(document);
  std::vector<std::string> reasons;
  int named = 0;
  const std::string iface = "<NetworkInterface";
  for (std::size_t at = xml.find(iface); at != std::string::npos; at = xml.find(iface, at + 1)) {
    const std::size_t k = at + iface.size();
    if (k < xml.size() && word_char(xml[k])) continue;  // <NetworkInterfaceAddress>, below
    const std::size_t gt = xml.find('>', k);
    const std::string attrs = xml.substr(k, gt == std::string::npos ? std::string::npos : gt - k);
    ++named;
    const std::string name = attribute(attrs, "name");
    const std::string address = attribute(attrs, "address");
    if (attribute(attrs, "autodetermine") == "true") {
      reasons.push_back("an interface is autodetermined");
    } else if (!name.empty() && !is_loopback_interface(name)) {
      reasons.push_back("interface '" + name + "' is not a loopback interface of this host");
    } else if (name.empty() && !is_loopback_address(address)) {
      reasons.push_back("interface address '" + address + "' is not a loopback address");
    }
  }
  const std::string open = "<NetworkInterfaceAddress>", close = "</NetworkInterfaceAddress>";
  for (std::size_t at = xml.find(open); at != std::string::npos; at = xml.find(open, at + 1)) {
    const std::size_t end = xml.find(close, at);
    if (end == std::string::npos) break;
    ++named;
    std::stringstream items(xml.substr(at + open.size(), end - at - open.size()));
    std::string item;
    while (std::getline(items, item, ',')) {
      item = std::string(common::trim(item));
      if (!is_loopback_interface(item) && !is_loopback_address(item)) {
        reasons.push_back("interface '" + item + "' is not a loopback interface of this host");
      }
    }
  }
  if (named == 0) return where + " names no network interface: Cyclone picks one itself";
  std::string out;
  for (const auto& r : reasons)
    out += (out.empty() ? where + ": " : "; ") + r;
  return out;
}

}  // namespace

std::string network_exposure(const std::string& setting,
                             const std::function<const char*(const char*)>& getenv) {
  std::string value = setting;
  std::string where = "the DDS config";
  if (value.empty()) {
    const char* uri = getenv("CYCLONEDDS_URI");
    value = uri == nullptr ? "" : uri;
    where = "CYCLONEDDS_URI";
    if (value.empty()) {
      return "no Cyclone DDS configuration (dds.config_file and CYCLONEDDS_URI are empty): "
             "Cyclone picks a network interface itself and uses multicast";
    }
  }
  std::vector<std::string> parts;
  if (value.find('<') != std::string::npos) {
    parts.push_back(value);
  } else {
    std::stringstream items(value);
    std::string item;
    while (std::getline(items, item, ','))
      if (!item.empty()) parts.push_back(item);
  }
  std::string out;
  bool any_interface = false;
  for (const std::string& part : parts) {
    std::string xml = part;
    std::string from = where;
    if (part.find('<') == std::string::npos) {
      std::string path = part.starts_with("file://") ? part.substr(7) : part;
      std::ifstream in(path);
      if (!in) return where + ": '" + path + "' cannot be read";
      std::ostringstream text;
      text << in.rdbuf();
      xml = text.str();
      from = path;
    }
    const std::string r = xml_exposure(xml, from);
    if (r.find("names no network interface") != std::string::npos) continue;
    any_interface = true;
    if (!r.empty()) out += (out.empty() ? "" : "; ") + r;
  }
  if (!any_interface) return where + " names no network interface: Cyclone picks one itself";
  return out;
}

}  // namespace hapticd::daemon::dds
