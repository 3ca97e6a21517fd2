// Takes hapticd's topics off DDS as the serialized bytes that were on the wire, for a bag: the
// readers (the writer's reliability and durability, deep histories of their own) and the drain
// pass. hapticd-record runs it in its own process; the daemon's [record] in a thread of its own
// (docs/RECORDING.md, "The daemon records itself").
#pragma once

#include <dds/dds.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <vector>

#include "hapticd/daemon/bag/topics.hpp"
#include "hapticd/daemon/dds/entity.hpp"

namespace hapticd::daemon::bag {

/// The reader QoS for a topic the daemon offers with `kind`: its reliability and durability, with
/// a deep history (4096 for the state topics) so that a late pass queues rather than loses.
dds::Qos reader_qos(QosKind kind);

/// Where the samples go: (index into topics(), the writer's source timestamp in ns since the
/// epoch, the CDR with its encapsulation header). false stops the pass (the sink keeps why).
using MessageSink = std::function<bool(std::size_t, std::int64_t, std::span<const std::uint8_t>)>;

class TopicTap {
 public:
  /// One reader per topic on `participant` (which must outlive this). Throws dds::DdsError.
  TopicTap(const dds::Participant& participant, std::vector<const BagTopic*> topics);
  TopicTap(const TopicTap&) = delete;
  TopicTap& operator=(const TopicTap&) = delete;
  ~TopicTap();

  [[nodiscard]] const std::vector<const BagTopic*>& topics() const noexcept { return topics_; }

  /// One pass: after a pass that took samples, sleeps 10 ms (the readers' histories hold what
  /// arrives meanwhile: a wake-up per pass, not per sample), else waits up to 20 ms for data; then
  /// takes every sample waiting on every reader into `sink`. Returns the samples taken, or -1
  /// when the sink refused one or the wait failed (error()).
  long pass(const MessageSink& sink);

  [[nodiscard]] const std::string& error() const noexcept { return error_; }

 private:
  struct Reader;
  std::vector<const BagTopic*> topics_;
  std::vector<std::unique_ptr<Reader>> readers_;
  dds::Entity waitset_;
  std::vector<std::uint8_t> buffer_;
  bool busy_ = false;
  std::string error_;
};

}  // namespace hapticd::daemon::bag
