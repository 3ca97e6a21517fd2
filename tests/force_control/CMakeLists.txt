hapticd_add_test(NAME force_control_test
  SOURCES
    adaptation_test.cpp
    controller_test.cpp
    ideal_test.cpp
    limits_test.cpp
    passivity_test.cpp
    profiles_test.cpp
    settings_test.cpp
    udp_protocol_test.cpp
  LIBS hapticd::force_control hapticd::test_support
  # The property and wall tests run 100 000+ ticks: minutes under the sanitizers.
  TIMEOUT 600)
