# hapticd-record: records hapticd's DDS topics into a rosbag2 bag (sqlite3 storage, CDR as on the
# wire). hapticd_bag (the topic table, the bag writer and reader, the decoders of the glove and
# contacts messages) is shared with hapticd-replay, hapticd-glove-sim and hapticd-explore.
find_package(CLI11 REQUIRED)
find_package(SQLite3 REQUIRED)
add_library(hapticd_bag STATIC bag_topics.cpp bag_writer.cpp bag_reader.cpp bag_glove_raw.cpp
  bag_contacts.cpp)
target_include_directories(hapticd_bag PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hapticd_bag PUBLIC hapticd::daemon_dds SQLite::SQLite3 PRIVATE hapticd_warnings)
add_executable(hapticd-record main.cpp)
target_link_libraries(hapticd-record PRIVATE hapticd_bag hapticd::tools_common hapticd::daemon_dds
  CLI11::CLI11 hapticd_warnings)
