# hapticd_daemon_bag: rosbag2 bags (sqlite3 storage, CDR as on the wire; docs/RECORDING.md). The
# topic table, the bag writer and reader, the decoders of the glove, contacts and hand state
# messages, and the recorder the daemon's [record] runs. Internal library of the daemon module
# (like daemon/dds), also used by hapticd-record, hapticd-replay, hapticd-glove-sim,
# hapticd-explore and the tests. Plain add_library: hapticd_add_module allows one library per
# folder.
find_package(SQLite3 REQUIRED)

# hapticd_daemon_bag_read: reading a bag (sqlite3 and CDR decoding only, no DDS), what the `sim`
# force plug-in links to serve a bag's wrist poses (plugin_config motion=bag:DIR) without pulling
# Cyclone into a device plug-in.
add_library(hapticd_daemon_bag_read STATIC
  src/reader.cpp
  src/glove_raw.cpp
  src/contacts.cpp
  src/wrist_poses.cpp)
add_library(hapticd::daemon_bag_read ALIAS hapticd_daemon_bag_read)
target_include_directories(hapticd_daemon_bag_read PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hapticd_daemon_bag_read PUBLIC SQLite::SQLite3 PRIVATE hapticd_warnings)

add_library(hapticd_daemon_bag STATIC
  src/topics.cpp
  src/writer.cpp
  src/recorder.cpp)
add_library(hapticd::daemon_bag ALIAS hapticd_daemon_bag)
target_include_directories(hapticd_daemon_bag PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hapticd_daemon_bag PUBLIC hapticd::daemon_dds hapticd::daemon_bag_read
  PRIVATE hapticd_warnings)
