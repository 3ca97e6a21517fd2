#include "hapticd/daemon/dds/entity.hpp"

#include <filesystem>
#include <map>
#include <mutex>

namespace hapticd::daemon::dds {

dds_return_t check(dds_return_t rc, std::string_view what) {
  if (rc < 0) {
    throw DdsError("dds: " + std::string(what) + ": " + dds_strretcode(rc));
  }
  return rc;
}

void Entity::reset() noexcept {
  if (handle_ > 0) dds_delete(handle_);
  handle_ = 0;
}

namespace {

// Domains created with an explicit configuration, shared by the participants of this process.
struct ConfiguredDomain {
  Entity domain;
  std::string config;
  int participants = 0;
};

std::mutex& registry_mutex() {
  static std::mutex m;
  return m;
}

std::map<std::uint32_t, ConfiguredDomain>& registry() {
  static std::map<std::uint32_t, ConfiguredDomain> r;
  return r;
}

// A Cyclone configuration string from the setting: XML and URIs as they are, paths as file://.
std::string config_string(const std::string& setting) {
  if (setting.starts_with("<") || setting.find("://") != std::string::npos) return setting;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(setting, ec)) {
    throw DdsError("dds: config file '" + setting + "': not a readable regular file");
  }
  return "file://" + std::filesystem::absolute(setting).string();
}

}  // namespace

Participant::Participant(const ParticipantConfig& config) : domain_id_(config.domain_id) {
  if (config.domain_id > 232) {
    throw DdsError("dds: domain_id = " + std::to_string(config.domain_id) +
                   ": out of range 0..232");
  }
  if (!config.config.empty()) {
    const std::string cfg = config_string(config.config);
    const std::scoped_lock lock(registry_mutex());
    auto& domains = registry();
    auto it = domains.find(config.domain_id);
    if (it == domains.end()) {
      const dds_entity_t d = dds_create_domain(config.domain_id, cfg.c_str());
      check(d, "create domain " + std::to_string(config.domain_id) + " with config '" +
                   config.config + "' (a participant of this process may already use the domain)");
      it = domains.emplace(config.domain_id, ConfiguredDomain{Entity(d), cfg, 0}).first;
    } else if (it->second.config != cfg) {
      throw DdsError("dds: domain " + std::to_string(config.domain_id) +
                     " already configured in this process with '" + it->second.config + "', not '" +
                     cfg + "'");
    }
    ++it->second.participants;
    domain_owned_ = true;
  }

  dds_qos_t* qos = dds_create_qos();
  dds_qset_userdata(qos, config.name.data(), config.name.size());
  try {
    apply_security(qos, config.security);
  } catch (...) {
    dds_delete_qos(qos);
    release_domain();
    throw;
  }
  const dds_entity_t p = dds_create_participant(config.domain_id, qos, nullptr);
  dds_delete_qos(qos);
  if (p < 0) {
    release_domain();
    std::string what = "create participant on domain " + std::to_string(config.domain_id);
    if (config.security.mode == SecurityMode::enforce) {
      what += " as enclave '" + config.security.enclave + "' of keystore '" +
              config.security.keystore +
              "' (a certificate, permissions or governance not signed by the keystore's CA, "
              "expired, or not matching the enclave)";
    }
    check(p, what);
  }
  participant_ = Entity(p);
}

Participant::~Participant() {
  participant_.reset();
  release_domain();
}

void Participant::release_domain() noexcept {
  if (domain_owned_) {
    const std::scoped_lock lock(registry_mutex());
    auto& domains = registry();
    auto it = domains.find(domain_id_);
    if (it != domains.end() && --it->second.participants == 0) domains.erase(it);
    domain_owned_ = false;
  }
}

Qos::Qos() : qos_(dds_create_qos()) {}
Qos::Qos(const Qos& other) : qos_(dds_create_qos()) {
  dds_copy_qos(qos_, other.qos_);
}
Qos& Qos::operator=(const Qos& other) {
  if (this != &other) dds_copy_qos(qos_, other.qos_);
  return *this;
}
Qos::~Qos() {
  dds_delete_qos(qos_);
}

Qos& Qos::reliable(std::chrono::milliseconds max_blocking) {
  dds_qset_reliability(qos_, DDS_RELIABILITY_RELIABLE, DDS_MSECS(max_blocking.count()));
  return *this;
}
Qos& Qos::best_effort() {
  dds_qset_reliability(qos_, DDS_RELIABILITY_BEST_EFFORT, 0);
  return *this;
}
Qos& Qos::keep_last(std::int32_t depth) {
  dds_qset_history(qos_, DDS_HISTORY_KEEP_LAST, depth);
  return *this;
}
Qos& Qos::keep_all() {
  dds_qset_history(qos_, DDS_HISTORY_KEEP_ALL, DDS_LENGTH_UNLIMITED);
  return *this;
}
Qos& Qos::volatile_durability() {
  dds_qset_durability(qos_, DDS_DURABILITY_VOLATILE);
  return *this;
}
Qos& Qos::transient_local() {
  dds_qset_durability(qos_, DDS_DURABILITY_TRANSIENT_LOCAL);
  return *this;
}
Qos& Qos::transient_local_history(std::int32_t depth) {
  dds_qset_durability(qos_, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_durability_service(qos_, 0, DDS_HISTORY_KEEP_LAST, depth, DDS_LENGTH_UNLIMITED,
                              DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
  return *this;
}

Topic::Topic(const Participant& participant, std::string name,
             const dds_topic_descriptor_t* descriptor, const Qos& qos)
    : name_(std::move(name)),
      topic_(check(
          dds_create_topic(participant.handle(), descriptor, name_.c_str(), qos.get(), nullptr),
          "create topic '" + name_ + "' of type '" + descriptor->m_typename + "'")) {}

std::uint32_t matched_readers(dds_entity_t writer) noexcept {
  dds_publication_matched_status_t st{};
  return dds_get_publication_matched_status(writer, &st) < 0 ? 0 : st.current_count;
}

std::uint32_t matched_writers(dds_entity_t reader) noexcept {
  dds_subscription_matched_status_t st{};
  return dds_get_subscription_matched_status(reader, &st) < 0 ? 0 : st.current_count;
}

}  // namespace hapticd::daemon::dds
