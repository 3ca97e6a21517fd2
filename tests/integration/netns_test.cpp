// tests/support/netns.hpp itself: the pair carries datagrams between its two namespaces and
// nowhere else, programs run inside a namespace see only its interfaces, netem delays what an end
// sends, bad addresses are refused, and everything is gone when the pair is.
#include "netns.hpp"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>

#include "hapticd/common/unique_fd.hpp"

namespace hapticd::test {
namespace {

using namespace std::chrono_literals;

// A UDP socket bound to `address`:`port` (0: any port), in the calling thread's namespace.
class Udp {
 public:
  Udp(const std::string& address, std::uint16_t port)
      : fd_(::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0)) {
    sockaddr_in sa = at(address, port);
    bound_ = fd_ && ::bind(fd_.get(), reinterpret_cast<sockaddr*>(&sa), sizeof sa) == 0;
    timeval tv{0, 100'000};
    if (fd_) ::setsockopt(fd_.get(), SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  [[nodiscard]] bool bound() const { return bound_; }
  bool send(const std::string& address, std::uint16_t port, const std::string& text) const {
    sockaddr_in sa = at(address, port);
    return ::sendto(fd_.get(), text.data(), text.size(), 0, reinterpret_cast<sockaddr*>(&sa),
                    sizeof sa) == static_cast<ssize_t>(text.size());
  }
  /// A datagram received within `timeout`, or "".
  std::string receive(std::chrono::milliseconds timeout) const {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      char buf[256];
      const ssize_t n = ::recv(fd_.get(), buf, sizeof buf, 0);
      if (n > 0) return std::string(buf, static_cast<std::size_t>(n));
    }
    return {};
  }

 private:
  static sockaddr_in at(const std::string& address, std::uint16_t port) {
    sockaddr_in sa{};
    sa.sin_family = AF_INET;
    sa.sin_port = htons(port);
    ::inet_pton(AF_INET, address.c_str(), &sa.sin_addr);
    return sa;
  }
  common::UniqueFd fd_;
  bool bound_ = false;
};

constexpr std::uint16_t kPort = 47123;

TEST(Netns, CarriesDatagramsBetweenItsNamespacesOnly) {
  std::string why;
  const auto net = NetnsPair::create({"10.200.1.1", "10.200.1.2"}, why);
  if (!net) GTEST_SKIP() << why;
  std::unique_ptr<Udp> rx;
  {
    const NetnsPair::Enter in_a(*net, net->a());
    rx = std::make_unique<Udp>("10.200.1.1", kPort);
  }
  ASSERT_TRUE(rx->bound()) << "10.200.1.1 is not an address of namespace " << net->a().ns;
  {
    const NetnsPair::Enter in_b(*net, net->b());
    const Udp tx("10.200.1.2", 0);
    ASSERT_TRUE(tx.bound());
    EXPECT_TRUE(tx.send("10.200.1.1", kPort, "over the veth"));
  }
  EXPECT_EQ(rx->receive(scaled(5000ms)), "over the veth");
  // The host's namespace has neither end nor a route to the pair's addresses.
  const Udp host("0.0.0.0", 0);
  (void)host.send("10.200.1.1", kPort, "from the host");
  EXPECT_EQ(rx->receive(300ms), "");
  EXPECT_FALSE(std::filesystem::exists("/sys/class/net/" + net->a().ifname));
}

TEST(Netns, ProgramsRunInsideANamespaceSeeOnlyItsInterfaces) {
  std::string why;
  const auto net = NetnsPair::create({"10.200.2.1", "10.200.2.2"}, why);
  if (!net) GTEST_SKIP() << why;
  const auto r = net->run(net->b(), "/bin/cat", {"/proc/net/dev"}, scaled(20000ms));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find(net->b().ifname + ":"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find(net->a().ifname + ":"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("eth0:"), std::string::npos) << r.out;
}

TEST(Netns, EverythingIsDeletedWithThePairAndNamesDiffer) {
  std::string why;
  std::string first_a;
  {
    const auto net = NetnsPair::create({"10.200.3.1", "10.200.3.2"}, why);
    if (!net) GTEST_SKIP() << why;
    first_a = net->a().ns;
    const auto other = NetnsPair::create({"10.200.3.1", "10.200.3.2"}, why);
    ASSERT_TRUE(other) << why;  // same addresses, its own namespaces: parallel tests never meet
    EXPECT_NE(other->a().ns, net->a().ns);
    EXPECT_NE(other->b().ifname, net->b().ifname);
    EXPECT_TRUE(std::filesystem::exists("/run/netns/" + first_a));
  }
  EXPECT_FALSE(std::filesystem::exists("/run/netns/" + first_a));
}

TEST(Netns, RefusesAddressesThatCouldBeRouted) {
  EXPECT_THROW(NetnsPair({"8.8.8.8", "10.200.4.2"}), NetnsError);
  EXPECT_THROW(NetnsPair({"10.200.4.1", "not-an-address"}), NetnsError);
  try {
    NetnsPair p({"10.200.4.1", "192.0.2.1"});
    FAIL() << "192.0.2.1 accepted";
  } catch (const NetnsError& e) {
    EXPECT_NE(std::string(e.what()).find("'192.0.2.1' is not a private"), std::string::npos)
        << e.what();
  }
}

// Datagrams from b's end to a's, the receiver bound in a, the sender in b.
struct Link {
  explicit Link(const NetnsPair& net) : net_(net) {
    const NetnsPair::Enter in_a(net, net.a());
    rx = std::make_unique<Udp>(net.a().address, kPort);
  }
  bool send(const std::string& text) const {
    const NetnsPair::Enter in_b(net_, net_.b());
    const Udp tx(net_.b().address, 0);
    return tx.send(net_.a().address, kPort, text);
  }
  const NetnsPair& net_;
  std::unique_ptr<Udp> rx;
};

void expect_delay_loss_and_reordering(const NetnsPair& net) {
  const Link link(net);
  ASSERT_TRUE(link.rx->bound());
  const auto sent = std::chrono::steady_clock::now();
  ASSERT_TRUE(link.send("late"));
  EXPECT_EQ(link.rx->receive(scaled(5000ms)), "late");
  // A lower bound only: the impairment holds the datagram at least its delay.
  EXPECT_GE(std::chrono::steady_clock::now() - sent, 190ms);

  // All lost: nothing arrives.
  net.impair(net.b(), Netem{100, 0, 0, 0});
  ASSERT_TRUE(link.send("lost"));
  EXPECT_EQ(link.rx->receive(500ms), "");

  // Half sent at once, half delayed: the order of arrival differs from the order of sending.
  net.impair(net.b(), Netem{0, 100, 0, 50});
  std::string order;
  for (char c = 'a'; c <= 't'; ++c)
    ASSERT_TRUE(link.send(std::string(1, c)));
  for (int i = 0; i < 20; ++i)
    order += link.rx->receive(scaled(5000ms));
  EXPECT_EQ(order.size(), 20U) << order;
  EXPECT_NE(order, "abcdefghijklmnopqrst");
  net.clear_impairment(net.b());
  ASSERT_TRUE(link.send("clear"));
  EXPECT_EQ(link.rx->receive(scaled(5000ms)), "clear");
}

TEST(Netns, NetemOnTheVethDelaysDropsAndReorders) {
  std::string why;
  const auto net = NetnsPair::create({"10.200.5.1", "10.200.5.2"}, why);
  if (!net) GTEST_SKIP() << why;
  const std::string no_netem = net->try_impair(net->b(), Netem{0, 200, 0, 0});
  if (!no_netem.empty()) GTEST_SKIP() << no_netem;
  expect_delay_loss_and_reordering(*net);
}

TEST(Netns, TheRelayLinkCarriesAndImpairsLikeNetem) {
  std::string why;
  const auto net = NetnsPair::create({"10.200.6.1", "10.200.6.2"}, why, NetnsLink::relay);
  if (!net) GTEST_SKIP() << why;
  EXPECT_EQ(net->link(), NetnsLink::relay);
  {
    const Link link(*net);
    ASSERT_TRUE(link.rx->bound());
    ASSERT_TRUE(link.send("through the relay"));
    EXPECT_EQ(link.rx->receive(scaled(5000ms)), "through the relay");
  }
  net->impair(net->b(), Netem{0, 200, 0, 0});
  expect_delay_loss_and_reordering(*net);
  const RelayCounts c = net->relay_counts(net->b());
  EXPECT_GE(c.dropped, 1U);
  EXPECT_GE(c.reordered, 1U);
  EXPECT_GE(c.carried, 22U);
}

TEST(Netns, AnImpairedPairIsMadeWithOrWithoutNetem) {
  std::string why, why_relay;
  const auto net =
      NetnsPair::create_impaired({"10.200.7.1", "10.200.7.2"}, Netem{0, 200, 0, 0}, why, why_relay);
  if (!net) GTEST_SKIP() << why;
  EXPECT_EQ(net->link() == NetnsLink::relay, !why_relay.empty()) << why_relay;
  const Link link(*net);
  const auto sent = std::chrono::steady_clock::now();
  ASSERT_TRUE(link.send("late"));
  EXPECT_EQ(link.rx->receive(scaled(5000ms)), "late");
  EXPECT_GE(std::chrono::steady_clock::now() - sent, 190ms);
}

}  // namespace
}  // namespace hapticd::test
