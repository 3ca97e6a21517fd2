// tests/support/netns.hpp: namespaces, veth pair, netem, through iproute2's `ip` and `tc`.
#include "netns.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <sstream>

namespace hapticd::test {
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

std::string run_iproute(const std::vector<std::string>& argv) {
  if (argv.empty() || argv[0].empty()) throw NetnsError("netns: iproute2 (ip, tc) not installed");
  const auto r = daemon::dds::test::run_command(argv, kCommandTimeout);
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

std::unique_ptr<NetnsPair> NetnsPair::create(const NetnsAddresses& addresses, std::string& why) {
  if (ip_program().empty()) {
    why = "network namespaces unavailable: iproute2's 'ip' is not installed (tools/setup-deps)";
    return nullptr;
  }
  try {
    return std::make_unique<NetnsPair>(addresses);
  } catch (const NetnsError& e) {
    why = std::string("network namespaces unavailable (needs root or CAP_NET_ADMIN): ") + e.what();
    return nullptr;
  }
}

NetnsPair::NetnsPair(const NetnsAddresses& addresses) {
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
    // Both ends made straight inside their namespaces: nothing appears in the host's.
    run_iproute({ip, "link", "add", a_.ifname, "netns", a_.ns, "type", "veth", "peer", "name",
                 b_.ifname, "netns", b_.ns});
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

void NetnsPair::teardown() noexcept {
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
  std::vector<std::string> argv{tc_program(), "-n",        side.ns, "qdisc", "replace",
                                "dev",        side.ifname, "root",  "netem"};
  if (netem.loss_percent > 0) argv.insert(argv.end(), {"loss", number(netem.loss_percent) + "%"});
  if (netem.delay_ms > 0) {
    argv.insert(argv.end(), {"delay", std::to_string(netem.delay_ms) + "ms"});
    if (netem.jitter_ms > 0) argv.push_back(std::to_string(netem.jitter_ms) + "ms");
  }
  if (netem.reorder_percent > 0) {
    if (netem.delay_ms <= 0) throw NetnsError("netns: netem reordering needs a delay");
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

void NetnsPair::clear_impairment(const NetnsSide& side) const {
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
                                               const std::vector<std::string>& env,
                                               const std::string& output_path) const {
  auto argv = command_in(side, exe, args);
  const std::string ip = argv.front();
  argv.erase(argv.begin());
  return std::make_unique<ChildProcess>(ip, argv, env, output_path);
}

daemon::dds::test::ToolResult NetnsPair::run(const NetnsSide& side, const std::string& exe,
                                             const std::vector<std::string>& args,
                                             std::chrono::milliseconds timeout) const {
  return daemon::dds::test::run_command(command_in(side, exe, args), timeout);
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

}  // namespace hapticd::test
