// The network of a test's own (tools/common's hapticd/tools/netns.hpp: two namespaces, a veth
// pair or a relay, netem), under the tests' names, and a child in a namespace as the tests'
// ChildProcess (its waits scaled under a sanitizer):
//
//   std::string why;
//   const auto net = hapticd::test::NetnsPair::create({"10.200.1.1", "10.200.1.2"}, why);
//   if (!net) GTEST_SKIP() << why;
//   auto d = spawn_in(*net, net->a(), exe, args, env, out_path);     // runs in namespace a
//   const auto r = net->run(net->b(), HAPTICD_BIN_DIR "/hapticd-echo", {...}, 30s);
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "daemon_process.hpp"
#include "hapticd/tools/netns.hpp"
#include "run_tool.hpp"

namespace hapticd::test {

using tools::Netem;
using tools::NetnsAddresses;
using tools::NetnsError;
using tools::NetnsLink;
using tools::NetnsPair;
using tools::NetnsSide;
using tools::RelayCounts;
using tools::run_iproute;

/// Starts `exe` inside `side`'s namespace, its output to `output_path` (ChildProcess: killed if
/// the test leaves it running). `ip netns exec` execs the program, so the pid is the program's.
inline std::unique_ptr<ChildProcess> spawn_in(const NetnsPair& net, const NetnsSide& side,
                                              const std::string& exe,
                                              const std::vector<std::string>& args,
                                              const std::vector<std::string>& env,
                                              const std::string& output_path) {
  auto argv = net.command_in(side, exe, args);
  const std::string ip = argv.front();
  argv.erase(argv.begin());
  return std::make_unique<ChildProcess>(ip, argv, env, output_path);
}

}  // namespace hapticd::test
