// hapticd/tools/netns.hpp: namespaces, veth pair, netem, through iproute2's `ip` and `tc`.
#include "hapticd/tools/netns.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <linux/if.h>
#include <linux/if_tun.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

namespace hapticd::tools {
namespace {

constexpr std::chrono::seconds kCommandTimeout{20};
constexpr const char* kNamePrefix = "hapticd-t";  // + pid + "-" + counter + "a"/"b"

std::string find_program(const char* name) {
  for (const char* dir : {"/usr/sbin/", "/sbin/", "/usr/bin/", "/bin/"}) {
    const std::string p = std::string(dir) + name;
    if (::access(p.c_str(), X_OK) == 0) return p;
  }
  return {};
}

std::string ip_program() {
  static const std::string p = find_program("ip");
  return p;
}

std::string tc_program() {
  static const std::string p = find_program("tc");
  return p;
}

std::string join(const std::vector<std::string>& argv) {
  std::string s;
  for (const auto& a : argv) {
    if (!s.empty()) s += ' ';
    s += a;
  }
  return s;
}

std::string number(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

// A private IPv4 address (RFC 1918): the pair must never carry an address that is routed.
void require_private_address(const std::string& text) {
  in_addr a{};
  if (::inet_pton(AF_INET, text.c_str(), &a) != 1) {
    throw NetnsError("netns: address '" + text + "' is not a dotted IPv4 address");
  }
  const std::uint32_t h = ntohl(a.s_addr);
  const bool is_private = (h >> 24) == 10 || (h >> 20) == (172u << 4 | 1u) || (h >> 16) == 0xc0a8u;
  if (!is_private) {
    throw NetnsError("netns: address '" + text +
                     "' is not a private (RFC 1918) address; use 10.200.x.y");
  }
}

// Namespaces named by a test process that no longer runs (killed by a ctest timeout: no
// destructor ran) are deleted; those of live processes are left alone.
void sweep_stale_namespaces() {
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/run/netns", ec)) {
    const std::string name = e.path().filename().string();
    if (!name.starts_with(kNamePrefix)) continue;
    const std::string rest = name.substr(std::strlen(kNamePrefix));
    const auto dash = rest.find('-');
    if (dash == std::string::npos || dash == 0) continue;
    pid_t pid = 0;
    try {
      pid = static_cast<pid_t>(std::stol(rest.substr(0, dash)));
    } catch (const std::exception&) {
      continue;
    }
    if (pid <= 0 || pid == ::getpid()) continue;
    if (::kill(pid, 0) == 0 || errno != ESRCH) continue;
    try {
      run_iproute({ip_program(), "netns", "del", name});
    } catch (const NetnsError&) {
      // Another test process may have swept it at the same time.
    }
  }
}

}  // namespace

// The relay link's thread: reads each IP packet one tun device sends, and after the sender's
// impairment (netem's model: loss, then a delay of delay +/- jitter, or none for a reordered one)
// writes it into the other tun device.
class NetnsPair::Relay {
 public:
  Relay(int fd_a, int fd_b) : fds_{fd_a, fd_b} {
    if (::pipe2(wake_, O_CLOEXEC | O_NONBLOCK) != 0) {
      ::close(fd_a);
      ::close(fd_b);
      throw NetnsError("netns: relay: pipe: " + std::string(std::strerror(errno)));
    }
    thread_ = std::thread([this] { run(); });
  }
  ~Relay() {
    stop_ = true;
    const char c = 0;
    (void)!::write(wake_[1], &c, 1);
    thread_.join();
    for (int fd : {fds_[0], fds_[1], wake_[0], wake_[1]})
      ::close(fd);
  }
  Relay(const Relay&) = delete;
  Relay& operator=(const Relay&) = delete;

  void set(int from, const Netem& netem) {
    const std::lock_guard<std::mutex> lock(mutex_);
    netem_[from] = netem;
  }
  RelayCounts counts(int from) {
    const std::lock_guard<std::mutex> lock(mutex_);
    return counts_[from];
  }

 private:
  using Clock = std::chrono::steady_clock;
  struct Pending {
    int to;
    std::vector<char> packet;
  };

  void run() {
    std::mt19937_64 rng(20);  // seeded: the same impairment pattern every run
    std::multimap<Clock::time_point, Pending> queue;  // stable: equal times keep their order
    std::vector<char> buf(65536);
    while (!stop_) {
      int timeout_ms = 100;
      if (!queue.empty()) {
        const auto left = queue.begin()->first - Clock::now();
        timeout_ms = static_cast<int>(
            std::max<std::int64_t>(0, std::chrono::ceil<std::chrono::milliseconds>(left).count()));
      }
      pollfd p[3] = {{fds_[0], POLLIN, 0}, {fds_[1], POLLIN, 0}, {wake_[0], POLLIN, 0}};
      (void)::poll(p, 3, timeout_ms);
      for (int from = 0; from < 2; ++from) {
        if ((p[from].revents & POLLIN) == 0) continue;
        for (;;) {
          const ssize_t n = ::read(fds_[from], buf.data(), buf.size());
          if (n <= 0) break;
          carry(from, buf.data(), static_cast<std::size_t>(n), rng, queue);
        }
      }
      const auto now = Clock::now();
      while (!queue.empty() && queue.begin()->first <= now) {
        const Pending& q = queue.begin()->second;
        (void)!::write(fds_[q.to], q.packet.data(), q.packet.size());
        queue.erase(queue.begin());
      }
    }
  }

  void carry(int from, const char* data, std::size_t size, std::mt19937_64& rng,
             std::multimap<Clock::time_point, Pending>& queue) {
    Netem n;
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      n = netem_[from];
    }
    std::uniform_real_distribution<double> percent(0.0, 100.0);
    const int to = 1 - from;
    if (n.loss_percent > 0 && percent(rng) < n.loss_percent) {
      const std::lock_guard<std::mutex> lock(mutex_);
      ++counts_[from].dropped;
      return;
    }
    double delay_ms = n.delay_ms;
    if (n.jitter_ms > 0) {
      delay_ms += std::uniform_real_distribution<double>(-n.jitter_ms, n.jitter_ms)(rng);
    }
    bool reordered = false;
    if (n.reorder_percent > 0 && percent(rng) < n.reorder_percent) {
      delay_ms = 0;
      reordered = true;
    }
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      ++counts_[from].carried;
      if (reordered && !queue.empty()) ++counts_[from].reordered;
    }
    if (delay_ms <= 0) {
      (void)!::write(fds_[to], data, size);
      return;
    }
    const auto due = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                        std::chrono::duration<double, std::milli>(delay_ms));
    queue.emplace(due, Pending{to, std::vector<char>(data, data + size)});
  }

  std::array<int, 2> fds_;
  int wake_[2] = {-1, -1};
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::array<Netem, 2> netem_{};
  std::array<RelayCounts, 2> counts_{};
  std::thread thread_;
};

std::string run_iproute(const std::vector<std::string>& argv) {
  if (argv.empty() || argv[0].empty()) throw NetnsError("netns: iproute2 (ip, tc) not installed");
  const auto r = run_command(argv, kCommandTimeout);
  if (r.exit_code != 0) {
    std::string msg = r.out + r.err;
    while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' '))
      msg.pop_back();
    throw NetnsError(
        "netns: '" + join(argv) + "' failed (" +
        (r.exit_code < 0 ? std::string("timed out") : "exit " + std::to_string(r.exit_code)) +
        "): " + msg);
  }
  return r.out;
}

std::unique_ptr<NetnsPair> NetnsPair::create(const NetnsAddresses& addresses, std::string& why,
                                             NetnsLink link) {
  if (ip_program().empty()) {
    why = "network namespaces unavailable: iproute2's 'ip' is not installed (tools/setup-deps)";
    return nullptr;
  }
  try {
    return std::make_unique<NetnsPair>(addresses, link);
  } catch (const NetnsError& e) {
    why = std::string("network namespaces unavailable (needs root or CAP_NET_ADMIN): ") + e.what();
    return nullptr;
  }
}

std::unique_ptr<NetnsPair> NetnsPair::create_impaired(const NetnsAddresses& addresses,
                                                      const Netem& netem, std::string& why,
                                                      std::string& why_relay) {
  auto pair = create(addresses, why, NetnsLink::veth);
  if (!pair) return nullptr;
  why_relay = pair->try_impair(pair->a(), netem);
  if (why_relay.empty()) why_relay = pair->try_impair(pair->b(), netem);
  if (why_relay.empty()) return pair;
  pair.reset();
  pair = create(addresses, why, NetnsLink::relay);
  if (!pair) return nullptr;
  pair->impair(pair->a(), netem);
  pair->impair(pair->b(), netem);
  return pair;
}

NetnsPair::NetnsPair(const NetnsAddresses& addresses, NetnsLink link) : link_(link) {
  require_private_address(addresses.a);
  require_private_address(addresses.b);
  if (addresses.prefix < 8 || addresses.prefix > 30) {
    throw NetnsError("netns: prefix /" + std::to_string(addresses.prefix) + " out of range 8..30");
  }
  static std::atomic<int> counter{0};
  const std::string id = std::to_string(::getpid()) + "-" + std::to_string(counter++);
  a_ = {kNamePrefix + id + "a", "ht" + id + "a", addresses.a};
  b_ = {kNamePrefix + id + "b", "ht" + id + "b", addresses.b};
  if (a_.ifname.size() > 15) throw NetnsError("netns: interface name too long: " + a_.ifname);
  sweep_stale_namespaces();
  const std::string ip = ip_program();
  const std::string prefix = "/" + std::to_string(addresses.prefix);
  try {
    run_iproute({ip, "netns", "add", a_.ns});
    made_a_ = true;
    run_iproute({ip, "netns", "add", b_.ns});
    made_b_ = true;
    if (link_ == NetnsLink::veth) {
      // Both ends made straight inside their namespaces: nothing appears in the host's.
      run_iproute({ip, "link", "add", a_.ifname, "netns", a_.ns, "type", "veth", "peer", "name",
                   b_.ifname, "netns", b_.ns});
    } else {
      // Each tun device made by this thread inside its namespace; it lives while its fd is open.
      const int fa = open_tun(a_);
      int fb = -1;
      try {
        fb = open_tun(b_);
      } catch (...) {
        ::close(fa);
        throw;
      }
      relay_ = std::make_unique<Relay>(fa, fb);
    }
    for (const NetnsSide* s : {&a_, &b_}) {
      run_iproute({ip, "-n", s->ns, "addr", "add", s->address + prefix, "dev", s->ifname});
      run_iproute({ip, "-n", s->ns, "link", "set", s->ifname, "up"});
      run_iproute({ip, "-n", s->ns, "link", "set", "lo", "up"});
    }
  } catch (...) {
    teardown();
    throw;
  }
}

NetnsPair::~NetnsPair() {
  teardown();
}

int NetnsPair::open_tun(const NetnsSide& side) const {
  const Enter in(*this, side);
  const int fd = ::open("/dev/net/tun", O_RDWR | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) throw NetnsError("netns: open /dev/net/tun: " + std::string(std::strerror(errno)));
  ifreq ifr{};
  ifr.ifr_flags = IFF_TUN | IFF_NO_PI;
  side.ifname.copy(ifr.ifr_name, IFNAMSIZ - 1);
  if (::ioctl(fd, TUNSETIFF, &ifr) != 0) {
    const std::string err = std::strerror(errno);
    ::close(fd);
    throw NetnsError("netns: TUNSETIFF " + side.ifname + " in " + side.ns + ": " + err);
  }
  return fd;
}

void NetnsPair::teardown() noexcept {
  relay_.reset();  // closes the tun devices
  // Deleting a namespace deletes the veth end inside it, and with it the peer.
  for (auto [made, side] : {std::pair{&made_a_, &a_}, std::pair{&made_b_, &b_}}) {
    if (!*made) continue;
    try {
      run_iproute({ip_program(), "netns", "del", side->ns});
    } catch (const std::exception&) {
      // Nothing more to do: a later pair's sweep deletes it once this process has gone.
    }
    *made = false;
  }
}

void NetnsPair::impair(const NetnsSide& side, const Netem& netem) const {
  if (netem.reorder_percent > 0 && netem.delay_ms <= 0) {
    throw NetnsError("netns: netem reordering needs a delay");
  }
  if (relay_) {
    relay_->set(side.ns == b_.ns ? 1 : 0, netem);
    return;
  }
  std::vector<std::string> argv{tc_program(), "-n",        side.ns, "qdisc", "replace",
                                "dev",        side.ifname, "root",  "netem"};
  if (netem.loss_percent > 0) argv.insert(argv.end(), {"loss", number(netem.loss_percent) + "%"});
  if (netem.delay_ms > 0) {
    argv.insert(argv.end(), {"delay", std::to_string(netem.delay_ms) + "ms"});
    if (netem.jitter_ms > 0) argv.push_back(std::to_string(netem.jitter_ms) + "ms");
  }
  if (netem.reorder_percent > 0) {
    argv.insert(argv.end(), {"reorder", number(netem.reorder_percent) + "%", "50%"});
  }
  if (tc_program().empty()) throw NetnsError("netns: iproute2's 'tc' is not installed");
  run_iproute(argv);
}

std::string NetnsPair::try_impair(const NetnsSide& side, const Netem& netem) const {
  try {
    impair(side, netem);
    return {};
  } catch (const NetnsError& e) {
    return std::string("tc netem unavailable (a kernel without sch_netem?): ") + e.what();
  }
}

RelayCounts NetnsPair::relay_counts(const NetnsSide& side) const {
  return relay_ ? relay_->counts(side.ns == b_.ns ? 1 : 0) : RelayCounts{};
}

void NetnsPair::clear_impairment(const NetnsSide& side) const {
  if (relay_) {
    relay_->set(side.ns == b_.ns ? 1 : 0, Netem{});
    return;
  }
  try {
    run_iproute({tc_program(), "-n", side.ns, "qdisc", "del", "dev", side.ifname, "root"});
  } catch (const NetnsError&) {
    // No qdisc of ours there.
  }
}

std::vector<std::string> NetnsPair::command_in(const NetnsSide& side, const std::string& exe,
                                               const std::vector<std::string>& args) const {
  std::vector<std::string> argv{ip_program(), "netns", "exec", side.ns, exe};
  argv.insert(argv.end(), args.begin(), args.end());
  return argv;
}

std::unique_ptr<ChildProcess> NetnsPair::spawn(const NetnsSide& side, const std::string& exe,
                                               const std::vector<std::string>& args,
                                               const SpawnOptions& options) const {
  auto argv = command_in(side, exe, args);
  const std::string ip = argv.front();
  argv.erase(argv.begin());
  return std::make_unique<ChildProcess>(ip, argv, options);
}

ToolResult NetnsPair::run(const NetnsSide& side, const std::string& exe,
                          const std::vector<std::string>& args,
                          std::chrono::milliseconds timeout) const {
  return run_command(command_in(side, exe, args), timeout);
}

NetnsPair::Enter::Enter(const NetnsPair& pair, const NetnsSide& side) {
  (void)pair;  // the pair must outlive the scope; the namespace is named by `side`
  previous_ = ::open("/proc/thread-self/ns/net", O_RDONLY | O_CLOEXEC);
  if (previous_ < 0)
    throw NetnsError("netns: open /proc/thread-self/ns/net: " + std::string(std::strerror(errno)));
  const std::string path = "/run/netns/" + side.ns;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0 || ::setns(fd, CLONE_NEWNET) != 0) {
    const std::string err = std::strerror(errno);
    if (fd >= 0) ::close(fd);
    ::close(previous_);
    throw NetnsError("netns: cannot enter " + path + ": " + err);
  }
  ::close(fd);
}

NetnsPair::Enter::~Enter() {
  (void)::setns(previous_, CLONE_NEWNET);
  ::close(previous_);
}

}  // namespace hapticd::tools
