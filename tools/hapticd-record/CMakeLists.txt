# hapticd-record: records hapticd's DDS topics into a rosbag2 bag (sqlite3 storage, CDR as on the
# wire). The bag code (topic table, writer, reader, decoders) is the daemon's hapticd::daemon_bag,
# shared with the daemon's own [record], hapticd-replay, hapticd-glove-sim and hapticd-explore.
find_package(CLI11 REQUIRED)
add_executable(hapticd-record main.cpp)
target_link_libraries(hapticd-record PRIVATE hapticd::daemon_bag hapticd::tools_common
  hapticd::daemon_dds CLI11::CLI11 hapticd_warnings)
