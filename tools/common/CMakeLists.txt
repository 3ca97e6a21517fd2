# Code the command-line tools and the tests share: the CLI11 usage-error convention (exit 2),
# utc_now, the SIGINT/SIGTERM stop request (stop_signal.hpp), the child-process spawner
# (process.hpp), a program run to its end with its output (run_command.hpp), DDS domain claims
# (domain_claim.hpp; tests claim through tests/support/test_domain.hpp) and a network of its own
# (netns.hpp: two namespaces and a veth pair, for hapticd-soak --force-via udp-netns and the
# tests, through tests/support/netns.hpp). Tools and tests only: a module may not use it (a
# module's own code goes in common/ or the module).
find_package(CLI11 REQUIRED)
add_library(hapticd_tools_common STATIC src/process.cpp src/utc.cpp src/domain_claim.cpp
                                       src/stop_signal.cpp src/run_command.cpp src/netns.cpp)
add_library(hapticd::tools_common ALIAS hapticd_tools_common)
target_include_directories(hapticd_tools_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hapticd_tools_common PUBLIC CLI11::CLI11 Threads::Threads
  PRIVATE hapticd::common hapticd_warnings)
