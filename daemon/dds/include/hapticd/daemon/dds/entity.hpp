// Thin RAII layer over the Cyclone DDS C API: participant, QoS, topic, writer, reader.
// Set-up (constructors) throws DdsError naming what failed and why; per-sample calls
// (write, take) return codes and never throw.
#pragma once

#include <dds/dds.h>

#include <chrono>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

#include "hapticd/daemon/dds/security.hpp"

namespace hapticd::daemon::dds {

/// A DDS set-up step failed; the message names the step, the entity and Cyclone's reason.
class DdsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Returns rc when rc >= 0, else throws DdsError("<what>: <Cyclone's reason>").
dds_return_t check(dds_return_t rc, std::string_view what);

/// Owns one dds_entity_t and deletes it (and its children) on destruction. Move-only.
class Entity {
 public:
  Entity() noexcept = default;
  explicit Entity(dds_entity_t handle) noexcept : handle_(handle) {}
  Entity(Entity&& other) noexcept : handle_(std::exchange(other.handle_, 0)) {}
  Entity& operator=(Entity&& other) noexcept {
    if (this != &other) {
      reset();
      handle_ = std::exchange(other.handle_, 0);
    }
    return *this;
  }
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  ~Entity() { reset(); }

  [[nodiscard]] dds_entity_t handle() const noexcept { return handle_; }
  [[nodiscard]] explicit operator bool() const noexcept { return handle_ > 0; }
  void reset() noexcept;

 private:
  dds_entity_t handle_ = 0;
};

/// Where and how to join DDS: the daemon's [dds] settings.
struct ParticipantConfig {
  ParticipantConfig() = default;
  /// {domain, config, name} as the tools and tests write it; security off unless given.
  ParticipantConfig(std::uint32_t domain, std::string cfg, std::string participant_name,
                    SecurityConfig sec = {})
      : domain_id(domain),
        config(std::move(cfg)),
        name(std::move(participant_name)),
        security(std::move(sec)) {}

  /// DDS domain id, 0..232 (the DDSI port mapping limit).
  std::uint32_t domain_id = 0;
  /// Cyclone configuration: empty = CYCLONEDDS_URI (or Cyclone's defaults); otherwise a file path
  /// (e.g. config/dds/cyclonedds-loopback.xml), a file:// URI, or an inline XML fragment.
  std::string config;
  /// Participant name shown in discovery data (user data), e.g. "hapticd".
  std::string name = "hapticd";
  /// DDS Security (security.hpp): off, or the keystore enclave this participant authenticates as.
  SecurityConfig security;
};

/// A domain participant. When ParticipantConfig::config is set, the domain is created with that
/// configuration (one configuration per domain id and process: a second participant on the same
/// domain must name the same configuration or none).
class Participant {
 public:
  explicit Participant(const ParticipantConfig& config);
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;
  ~Participant();

  [[nodiscard]] dds_entity_t handle() const noexcept { return participant_.handle(); }
  [[nodiscard]] std::uint32_t domain_id() const noexcept { return domain_id_; }

 private:
  void release_domain() noexcept;

  std::uint32_t domain_id_ = 0;
  bool domain_owned_ = false;  ///< holds a reference in the configured-domain registry
  Entity participant_;
};

/// A dds_qos_t, built fluently. QoS of the hapticd topics: see qos.hpp.
class Qos {
 public:
  Qos();
  Qos(const Qos& other);
  Qos& operator=(const Qos& other);
  ~Qos();

  Qos& reliable(std::chrono::milliseconds max_blocking = std::chrono::milliseconds(100));
  Qos& best_effort();
  Qos& keep_last(std::int32_t depth);
  Qos& keep_all();
  Qos& volatile_durability();
  Qos& transient_local();
  /// Transient-local, and a late joiner gets the writer's last `depth` samples (the durability
  /// service's history; Cyclone keeps only the last one for it by default).
  Qos& transient_local_history(std::int32_t depth);

  [[nodiscard]] const dds_qos_t* get() const noexcept { return qos_; }

 private:
  dds_qos_t* qos_;
};

/// A topic: name + type (an idlc descriptor) in a participant.
class Topic {
 public:
  Topic(const Participant& participant, std::string name, const dds_topic_descriptor_t* descriptor,
        const Qos& qos);
  [[nodiscard]] dds_entity_t handle() const noexcept { return topic_.handle(); }
  [[nodiscard]] const std::string& name() const noexcept { return name_; }

 private:
  std::string name_;
  Entity topic_;
};

/// Number of readers (writers) currently matched with a writer (reader); 0 on error.
std::uint32_t matched_readers(dds_entity_t writer) noexcept;
std::uint32_t matched_writers(dds_entity_t reader) noexcept;

/// A data writer for samples of type T (an idlc-generated struct).
template <class T>
class Writer {
 public:
  Writer(const Participant& participant, const Topic& topic, const Qos& qos)
      : writer_(check(dds_create_writer(participant.handle(), topic.handle(), qos.get(), nullptr),
                      "create writer on topic '" + topic.name() + "'")) {}

  /// Publishes one sample: DDS_RETCODE_OK or a negative Cyclone return code. Never throws.
  dds_return_t write(const T& sample) noexcept { return dds_write(writer_.handle(), &sample); }

  /// Same, with the source timestamp given (ns since the Unix epoch).
  dds_return_t write(const T& sample, dds_time_t source_time) noexcept {
    return dds_write_ts(writer_.handle(), &sample, source_time);
  }

  [[nodiscard]] std::uint32_t matched() const noexcept { return matched_readers(writer_.handle()); }
  [[nodiscard]] dds_entity_t handle() const noexcept { return writer_.handle(); }

 private:
  Entity writer_;
};

/// A data reader for samples of type T, with a wait-for-data helper.
template <class T>
class Reader {
 public:
  Reader(const Participant& participant, const Topic& topic, const Qos& qos)
      : reader_(check(dds_create_reader(participant.handle(), topic.handle(), qos.get(), nullptr),
                      "create reader on topic '" + topic.name() + "'")),
        waitset_(check(dds_create_waitset(participant.handle()),
                       "create waitset for topic '" + topic.name() + "'")),
        condition_(check(dds_create_readcondition(reader_.handle(), DDS_ANY_STATE),
                         "create read condition for topic '" + topic.name() + "'")) {
    check(dds_waitset_attach(waitset_.handle(), condition_.handle(), 0),
          "attach read condition for topic '" + topic.name() + "'");
  }

  /// Waits until a sample is available or the timeout passes; true when data is available.
  bool wait(std::chrono::nanoseconds timeout) noexcept {
    return dds_waitset_wait(waitset_.handle(), nullptr, 0, timeout.count()) > 0;
  }

  /// Takes up to max_samples samples (loaned, no copy) and calls f(const T&, const
  /// dds_sample_info_t&) for each valid one. Returns the number of valid samples, or a negative
  /// Cyclone return code.
  template <class F>
  int take(F&& f, std::uint32_t max_samples = 32) {
    constexpr std::uint32_t kMax = 64;
    void* buffers[kMax] = {};
    dds_sample_info_t infos[kMax];
    const std::uint32_t n = max_samples < kMax ? max_samples : kMax;
    const dds_return_t got = dds_take(reader_.handle(), buffers, infos, n, n);
    if (got <= 0) return got;
    struct LoanGuard {
      dds_entity_t reader;
      void** buffers;
      dds_return_t count;
      ~LoanGuard() { dds_return_loan(reader, buffers, count); }
    } guard{reader_.handle(), buffers, got};
    int valid = 0;
    for (dds_return_t i = 0; i < got; ++i) {
      if (infos[i].valid_data) {
        ++valid;
        f(*static_cast<const T*>(buffers[i]), infos[i]);
      }
    }
    return valid;
  }

  [[nodiscard]] std::uint32_t matched() const noexcept { return matched_writers(reader_.handle()); }
  [[nodiscard]] dds_entity_t handle() const noexcept { return reader_.handle(); }

 private:
  Entity reader_;
  Entity waitset_;
  Entity condition_;
};

}  // namespace hapticd::daemon::dds
