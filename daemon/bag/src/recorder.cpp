#include "hapticd/daemon/bag/recorder.hpp"

#include <dds/ddsi/ddsi_serdata.h>
#include <time.h>

#include <string>
#include <thread>

#include "hapticd/daemon/dds/topics.hpp"

namespace hapticd::daemon::bag {
namespace {

std::int64_t wall_ns() {
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace

dds::Qos reader_qos(QosKind kind) {
  switch (kind) {
    case QosKind::kState:
      return dds::Qos().best_effort().keep_last(4096).volatile_durability();
    case QosKind::kLatched:
      return dds::Qos().reliable().keep_last(64).transient_local();
    case QosKind::kCommand:
      return dds::Qos().reliable().keep_last(256).volatile_durability();
  }
  return dds::Qos();
}

struct TopicTap::Reader {
  std::unique_ptr<dds::Topic> topic;
  dds::Entity reader;
  dds::Entity condition;
};

TopicTap::TopicTap(const dds::Participant& participant, std::vector<const BagTopic*> topics)
    : topics_(std::move(topics)) {
  waitset_ = dds::Entity(dds::check(dds_create_waitset(participant.handle()), "create waitset"));
  for (std::size_t i = 0; i < topics_.size(); ++i) {
    const auto& t = *topics_[i];
    auto r = std::make_unique<Reader>();
    r->topic = std::make_unique<dds::Topic>(participant, std::string(t.dds_name), t.descriptor,
                                            dds::qos_for_topic(t.dds_name));
    r->reader = dds::Entity(dds::check(dds_create_reader(participant.handle(), r->topic->handle(),
                                                         reader_qos(t.qos).get(), nullptr),
                                       "create reader on topic '" + std::string(t.dds_name) + "'"));
    r->condition =
        dds::Entity(dds::check(dds_create_readcondition(r->reader.handle(), DDS_ANY_STATE),
                               "create read condition on '" + std::string(t.dds_name) + "'"));
    dds::check(
        dds_waitset_attach(waitset_.handle(), r->condition.handle(), static_cast<dds_attach_t>(i)),
        "attach read condition on '" + std::string(t.dds_name) + "'");
    readers_.push_back(std::move(r));
  }
  buffer_.reserve(64 * 1024);
}

TopicTap::~TopicTap() {
  // The conditions before the waitset they are attached to, the readers before their topics.
  for (auto& r : readers_)
    r->condition.reset();
  waitset_.reset();
}

long TopicTap::pass(const MessageSink& sink) {
  if (busy_) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  } else {
    dds_attach_t triggered[16];
    const dds_return_t n = dds_waitset_wait(waitset_.handle(), triggered, 16, DDS_MSECS(20));
    if (n < 0) {
      error_ = std::string("waitset: ") + dds_strretcode(n);
      return -1;
    }
  }
  busy_ = false;
  constexpr std::uint32_t kBatch = 64;
  ddsi_serdata* samples[kBatch];
  dds_sample_info_t infos[kBatch];
  long taken = 0;
  bool ok = true;
  // Every reader, not only the triggered ones: one pass keeps all topics moving.
  for (std::size_t i = 0; i < readers_.size() && ok; ++i) {
    for (;;) {
      const dds_return_t got =
          dds_takecdr(readers_[i]->reader.handle(), samples, kBatch, infos, DDS_ANY_STATE);
      if (got <= 0) break;
      busy_ = true;
      const std::int64_t now = wall_ns();
      for (dds_return_t k = 0; k < got; ++k) {
        if (infos[k].valid_data && ok) {
          const std::uint32_t size = ddsi_serdata_size(samples[k]);
          buffer_.resize(size);
          ddsi_serdata_to_ser(samples[k], 0, size, buffer_.data());
          // The writer's source timestamp (its wall clock at dds_write, this host): the
          // session's own timing, not the moment of this pass.
          const std::int64_t ts = infos[k].source_timestamp > 0 ? infos[k].source_timestamp : now;
          ok = sink(i, ts, buffer_);
          ++taken;
        }
        ddsi_serdata_unref(samples[k]);
      }
      if (static_cast<std::uint32_t>(got) < kBatch || !ok) break;
    }
  }
  return ok ? taken : -1;
}

}  // namespace hapticd::daemon::bag
