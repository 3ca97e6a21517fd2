hapticd_add_test(NAME hapticd_hand_cli_test
  SOURCES hapticd_hand_cli_test.cpp
  LIBS hapticd::hand_model)
add_dependencies(hapticd_hand_cli_test hapticd-hand)


# hapticd-keystore: the layout, keys and signatures (verified with the openssl tool), bad input.
hapticd_add_test(NAME keystore_test SOURCES keystore_test.cpp LABELS tool)
add_dependencies(keystore_test hapticd-keystore)

# A 60 s soak of the daemon on simulated devices under injected faults (tools/hapticd-soak).
hapticd_add_test(NAME soak_test SOURCES soak_test.cpp LABELS soak TIMEOUT 150
  LIBS nlohmann_json::nlohmann_json)
add_dependencies(soak_test hapticd hapticd-mesh-import hapticd-soak demo-scene
  hapticd-force-bridge hapticd-force-sim hapticd-force-udp)
# Its choice of a DDS domain no daemon is on, and its refusal of a second daemon's samples (a
# short soak with an intruding writer).
hapticd_add_test(NAME soak_domain_test SOURCES soak_domain_test.cpp LABELS dds
  LIBS hapticd_soak_core)
add_dependencies(soak_domain_test hapticd hapticd-mesh-import demo-scene)

# The bound the soak judges each device fault against: in process, or through a bridge's link.
hapticd_add_test(NAME soak_bounds_test SOURCES soak_bounds_test.cpp LABELS tool
  LIBS hapticd_soak_core)

# tools/common's --mesh-importer option of hapticd-touch and hapticd-explore.
hapticd_add_test(NAME mesh_importer_test SOURCES mesh_importer_test.cpp LABELS tool
  LIBS hapticd::collision)

# Its report's text: printf_text, and a long fault note's line kept whole.
hapticd_add_test(NAME soak_report_text_test SOURCES soak_report_text_test.cpp LABELS tool
  LIBS hapticd_soak_core)

# tools/bench's table and docs writer on canned reports (the benchmarks themselves never run in CI).
find_package(Python3 COMPONENTS Interpreter REQUIRED)
add_test(NAME tools_bench_test
  COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/bench_test.py ${PROJECT_SOURCE_DIR})
set_tests_properties(tools_bench_test PROPERTIES LABELS tool TIMEOUT 30)

# Every command-line program: a usage error exits 2 (with CLI11's message), --help exits 0.
foreach(tool hapticd hapticd-ctl hapticd-echo hapticd-hand hapticd-glove-probe hapticd-glove-sim
             hapticd-calib-eval hapticd-calibrate hapticd-soak hapticd-touch hapticd-record hapticd-replay hapticd-explore hapticd-keystore hapticd-force-bridge make-demo-scene)
  add_test(NAME cli_usage_${tool}
    COMMAND sh -c "\"$0\" --no-such-option >/dev/null 2>&1; rc=$?; if [ $rc -ne 2 ]; then echo \"$0 --no-such-option: exit $rc, expected 2\"; exit 1; fi; \"$0\" --help >/dev/null"
      $<TARGET_FILE:${tool}>)
  set_tests_properties(cli_usage_${tool} PROPERTIES LABELS tool TIMEOUT 30)
endforeach()

# hapticd-record against hapticd on simulated devices, and hapticd-replay of its bag; the bag is
# read back by a reader that knows only the rosbag2 layout and the standard messages
# (rosbag2_reader.hpp, sqlite3).
find_package(SQLite3 REQUIRED)
hapticd_add_test(NAME record_test SOURCES record_test.cpp LABELS integration TIMEOUT 180
  LIBS SQLite::SQLite3 hapticd::daemon_dds hapticd::drivers_sim hapticd::calibration
    hapticd::hand_model)
add_dependencies(record_test hapticd hapticd-mesh-import hapticd-record hapticd-replay hapticd-glove-sim)

# hapticd-explore analyse on scripted sessions (bags written with BagWriter) against coverage
# computed analytically, and bad bags and scenes.
hapticd_add_test(NAME explore_test SOURCES explore_test.cpp LABELS tool
  LIBS hapticd::daemon_bag hapticd::force_control SQLite::SQLite3 nlohmann_json::nlohmann_json)
add_dependencies(explore_test hapticd-explore hapticd-mesh-import)

# The round trip over 60 s of the demo session (the daemon recording itself, a second daemon fed
# the bag's glove records, the bag replayed on DDS to hapticd-echo). Label tool: three minutes of
# wall time, so it is left out of the TSan pass (record_test's 10 s round trip runs there).
hapticd_add_test(NAME record_round_trip_test SOURCES record_round_trip_test.cpp LABELS tool
  TIMEOUT 600 LIBS SQLite::SQLite3 hapticd::daemon_dds hapticd::drivers_sim hapticd::calibration
    nlohmann_json::nlohmann_json)
target_compile_definitions(record_round_trip_test PRIVATE HAPTICD_DEMO_SCENE="${HAPTICD_DEMO_SCENE}")
add_dependencies(record_round_trip_test hapticd hapticd-mesh-import hapticd-replay hapticd-echo
  hapticd-glove-sim demo-scene)

# tests/support's ChildProcess leaves nothing running, not even when its parent is killed with
# SIGKILL (child_orphan_helper is that parent: it starts a child and a grandchild through it).
add_executable(child_orphan_helper child_orphan_helper.cpp)
target_link_libraries(child_orphan_helper PRIVATE hapticd::tools_common GTest::gtest
  hapticd_warnings)
target_include_directories(child_orphan_helper PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
hapticd_add_test(NAME child_process_test SOURCES child_process_test.cpp LABELS threads)
add_dependencies(child_process_test child_orphan_helper)
