# Tests of the daemon's DDS layer: all DDS traffic on loopback (config/dds/cyclonedds-loopback.xml).
hapticd_add_test(NAME dds_loopback_test
  SOURCES loopback_test.cpp
  LIBS hapticd::daemon_dds
  LABELS dds)
hapticd_add_test(NAME dds_spsc_ring_test
  SOURCES spsc_ring_test.cpp
  LIBS hapticd::daemon_dds hapticd::test_support
  LABELS threads)
hapticd_add_test(NAME dds_publisher_test
  SOURCES publisher_test.cpp
  LIBS hapticd::daemon_dds hapticd::test_support
  LABELS dds)
hapticd_add_test(NAME dds_command_test
  SOURCES command_test.cpp
  LIBS hapticd::daemon_dds
  LABELS dds)
hapticd_add_test(NAME dds_tools_test
  SOURCES tools_test.cpp
  LIBS hapticd::daemon_dds nlohmann_json::nlohmann_json
  LABELS dds)
add_dependencies(dds_tools_test hapticd-echo hapticd-ctl)
# DDS Security (docs/SECURITY.md): the settings and the network-exposure check, then an
# authenticated daemon participant against hapticd-echo / hapticd-ctl of other identities.
hapticd_add_test(NAME dds_security_settings_test
  SOURCES security_settings_test.cpp
  LIBS hapticd::daemon_dds)
hapticd_add_test(NAME dds_security_test
  SOURCES security_test.cpp
  LIBS hapticd::daemon_dds hapticd_keystore
  LABELS dds TIMEOUT 300)
add_dependencies(dds_security_test hapticd-echo hapticd-ctl)
