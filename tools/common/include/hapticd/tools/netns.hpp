// A network of a test's or a tool's own (hapticd-soak --force-via udp-netns): two network
// namespaces joined by a veth pair, with addresses the caller assigns (private 10.200.x.y/30
// addresses: nothing is routed, nothing leaves the machine), child processes run inside either
// namespace (`ip netns exec`), an optional `tc netem` impairment (loss, delay, reordering) on
// either end, and everything deleted when the object goes, even when the test fails. Where the
// kernel has no sch_netem, a relay link (a tun device in each namespace and a thread carrying the
// packets between them) applies the same impairments in user space. Names carry the test process's
// id and a counter, so parallel tests never meet; namespaces left by a test process that was killed
// (its id no longer running) are deleted by the next one that makes a pair.
//
// Needs root or CAP_NET_ADMIN and iproute2's `ip` (and `tc` for netem). Where a namespace cannot
// be made, NetnsPair::create returns null with the reason (a test's GTEST_SKIP, a tool's refusal):
//
//   std::string why;
//   const auto net = hapticd::tools::NetnsPair::create({"10.200.1.1", "10.200.1.2"}, why);
//   if (!net) GTEST_SKIP() << why;
//   auto d = net->spawn(net->a(), exe, args, options);        // runs in namespace a
//   const auto r = net->run(net->b(), HAPTICD_BIN_DIR "/hapticd-echo", {...}, 30s);
// Tests include tests/support/netns.hpp (the same names in hapticd::test, and spawn_in for the
// tests' ChildProcess).
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "hapticd/tools/process.hpp"
#include "hapticd/tools/run_command.hpp"

namespace hapticd::tools {

/// A namespace command that failed: the command line and what it printed.
class NetnsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The two addresses of the pair (IPv4, dotted) and their prefix length.
struct NetnsAddresses {
  std::string a;
  std::string b;
  int prefix = 30;
};

/// One end: its namespace, its veth interface (inside that namespace) and its address.
struct NetnsSide {
  std::string ns;
  std::string ifname;
  std::string address;
};

/// tc netem's impairment of the packets an interface sends. Zero = that impairment off.
struct Netem {
  double loss_percent = 0;
  int delay_ms = 0;
  int jitter_ms = 0;
  /// Packets sent at once (not delayed) out of order; needs delay_ms > 0.
  double reorder_percent = 0;
};

/// What a relay link has carried so far, per direction (a -> b, b -> a).
struct RelayCounts {
  std::uint64_t carried = 0;
  std::uint64_t dropped = 0;
  std::uint64_t reordered = 0;  ///< sent at once, ahead of delayed ones
};

/// What joins the two namespaces.
enum class NetnsLink {
  /// A veth pair; impair() puts tc netem on it.
  veth,
  /// One tun device in each namespace, and a thread of the test process that carries every IP
  /// packet from one to the other: impair() applies the same loss, delay, jitter and reordering
  /// there (netem's model, from a seeded generator). For kernels without sch_netem.
  relay,
};

class NetnsPair {
 public:
  /// The pair, or null with `why` saying what could not be done (no `ip`, not permitted, ...).
  static std::unique_ptr<NetnsPair> create(const NetnsAddresses& addresses, std::string& why,
                                           NetnsLink link = NetnsLink::veth);
  /// A pair with `netem` applied to what each end sends: a veth pair with tc netem where the
  /// kernel has it, else a relay link (`why_relay` then says why); null with `why` where no
  /// namespace can be made.
  static std::unique_ptr<NetnsPair> create_impaired(const NetnsAddresses& addresses,
                                                    const Netem& netem, std::string& why,
                                                    std::string& why_relay);
  /// Throws NetnsError where create would return null.
  explicit NetnsPair(const NetnsAddresses& addresses, NetnsLink link = NetnsLink::veth);
  ~NetnsPair();
  NetnsPair(const NetnsPair&) = delete;
  NetnsPair& operator=(const NetnsPair&) = delete;

  [[nodiscard]] const NetnsSide& a() const noexcept { return a_; }
  [[nodiscard]] const NetnsSide& b() const noexcept { return b_; }

  [[nodiscard]] NetnsLink link() const noexcept { return link_; }

  /// Applies `netem` to what `side`'s interface sends (replacing an earlier one). On a veth link
  /// through tc: throws NetnsError with tc's message when it cannot (a kernel without sch_netem
  /// says "Specified qdisc kind is unknown"); on a relay link, in the relay.
  void impair(const NetnsSide& side, const Netem& netem) const;
  /// impair, or the reason it cannot be done ("" when applied), for GTEST_SKIP.
  std::string try_impair(const NetnsSide& side, const Netem& netem) const;
  /// Removes an impairment of `side` (nothing when there is none).
  void clear_impairment(const NetnsSide& side) const;
  /// A relay link's counts of what `side` sent (zeros on a veth link).
  [[nodiscard]] RelayCounts relay_counts(const NetnsSide& side) const;

  /// The command line that runs `exe args...` inside `side`'s namespace.
  [[nodiscard]] std::vector<std::string> command_in(const NetnsSide& side, const std::string& exe,
                                                    const std::vector<std::string>& args) const;
  /// Starts `exe` inside `side`'s namespace (ChildProcess: killed when the object goes). `ip
  /// netns exec` execs the program, so the pid is the program's: a signal reaches it.
  std::unique_ptr<ChildProcess> spawn(const NetnsSide& side, const std::string& exe,
                                      const std::vector<std::string>& args,
                                      const SpawnOptions& options) const;
  /// Runs `exe` inside `side`'s namespace to its end (killed after `timeout`), capturing output.
  ToolResult run(const NetnsSide& side, const std::string& exe,
                 const std::vector<std::string>& args, std::chrono::milliseconds timeout) const;

  /// Moves the calling thread into `side`'s network namespace for the scope's life (setns):
  /// sockets and threads made meanwhile (a DDS participant's) stay in that namespace after it.
  class Enter {
   public:
    Enter(const NetnsPair& pair, const NetnsSide& side);
    ~Enter();
    Enter(const Enter&) = delete;
    Enter& operator=(const Enter&) = delete;

   private:
    int previous_ = -1;
  };

 private:
  class Relay;
  int open_tun(const NetnsSide& side) const;
  void teardown() noexcept;

  NetnsLink link_;
  NetnsSide a_;
  NetnsSide b_;
  bool made_a_ = false;
  bool made_b_ = false;
  std::unique_ptr<Relay> relay_;
};

/// Runs `ip ARGS...` (or another iproute2 program by full argv), returns its output; throws
/// NetnsError naming the command and its output when it fails or takes over 20 s.
std::string run_iproute(const std::vector<std::string>& argv);

}  // namespace hapticd::tools
