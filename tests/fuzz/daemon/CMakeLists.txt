# libFuzzer targets for the daemon's outside input: its configuration file and the command
# service's request validation. The sources under test are compiled into each fuzzer so that
# libFuzzer's coverage instrumentation sees them (the module libraries are built without it).
# config/hapticd.ini and friends: parse_config on arbitrary text.
hapticd_add_fuzzer(NAME fuzz_daemon_config
  SOURCES fuzz_daemon_config.cpp ${PROJECT_SOURCE_DIR}/daemon/src/config.cpp
    ${PROJECT_SOURCE_DIR}/daemon/src/config_keys.cpp ${PROJECT_SOURCE_DIR}/daemon/src/config_validate.cpp
    ${PROJECT_SOURCE_DIR}/common/src/ini.cpp ${PROJECT_SOURCE_DIR}/common/src/text.cpp
    ${PROJECT_SOURCE_DIR}/hand_model/src/side.cpp
  LIBS Eigen3::Eigen hapticd::daemon_bag)
# collision's header for the mesh-import ranges (constants only: nothing of collision is linked);
# daemon_bag for record.topics' names (its topic table, not instrumented); hand_model's side.hpp
# for glove.side (its one source file above).
target_include_directories(fuzz_daemon_config PRIVATE ${PROJECT_SOURCE_DIR}/daemon/include
  ${PROJECT_SOURCE_DIR}/collision/include ${PROJECT_SOURCE_DIR}/common/include
  ${PROJECT_SOURCE_DIR}/hand_model/include)

# hapticd/command/request: command name and argument as a client may send them.
hapticd_add_fuzzer(NAME fuzz_command
  SOURCES fuzz_command.cpp ${PROJECT_SOURCE_DIR}/daemon/dds/src/command.cpp
    ${PROJECT_SOURCE_DIR}/daemon/dds/src/entity.cpp ${PROJECT_SOURCE_DIR}/daemon/dds/src/security.cpp ${PROJECT_SOURCE_DIR}/daemon/dds/src/topics.cpp
    ${PROJECT_SOURCE_DIR}/common/src/text.cpp
  LIBS hapticd_dds_msgs Threads::Threads)
target_include_directories(fuzz_command PRIVATE ${PROJECT_SOURCE_DIR}/daemon/dds/include
  ${PROJECT_SOURCE_DIR}/daemon/dds/src ${PROJECT_SOURCE_DIR}/common/include)
