hapticd_add_test(NAME force_control_test
  SOURCES
    adaptation_test.cpp
    controller_test.cpp
    fault_bounds_test.cpp
    guidance_test.cpp
    ideal_test.cpp
    limits_test.cpp
    passivity_test.cpp
    profiles_test.cpp
    settings_test.cpp
    udp_protocol_test.cpp
  LIBS hapticd::force_control hapticd::test_support
  # The property and wall tests run 100 000+ ticks: minutes under the sanitizers.
  TIMEOUT 600)

# A simulated user on the simulated CyberForce (drivers_sim), guided along the demo tour.
hapticd_add_test(NAME force_control_guided_user_test
  SOURCES guided_user_test.cpp
  LIBS hapticd::force_control hapticd::drivers_sim hapticd::test_support
  TIMEOUT 600)

# What the force-device plug-ins share (force_control/plugins/plugin_items.hpp): the items of a
# plugin_config and the table of keys that takes them and writes the usage.
hapticd_add_test(NAME force_control_plugin_items_test
  SOURCES plugin_items_test.cpp
  INCLUDES ${PROJECT_SOURCE_DIR}/force_control/plugins
  LIBS hapticd::force_control)
