hapticd_add_test(NAME drivers_codec_test
  SOURCES codec_test.cpp
  LIBS hapticd::drivers hapticd::test_support)

hapticd_add_test(NAME drivers_profile_test
  SOURCES profile_test.cpp
  LIBS hapticd::drivers)

hapticd_add_test(NAME drivers_sim_model_test
  SOURCES sim_model_test.cpp
  LIBS hapticd::drivers_sim)

hapticd_add_test(NAME drivers_session_test
  SOURCES session_test.cpp
  LIBS hapticd::drivers hapticd::drivers_sim hapticd::test_support
  LABELS integration
  TIMEOUT 60)

hapticd_add_test(NAME drivers_force_sim_test
  SOURCES force_sim_test.cpp
  LIBS hapticd::drivers hapticd::drivers_sim hapticd::test_support)

hapticd_add_test(NAME drivers_sim_glove_test
  SOURCES sim_glove_test.cpp
  LIBS hapticd::drivers hapticd::drivers_sim)

hapticd_add_test(NAME drivers_tools_test
  SOURCES tools_test.cpp
  LIBS nlohmann_json::nlohmann_json hapticd::drivers hapticd::test_support hapticd::daemon_bag
  LABELS integration
  TIMEOUT 90)
add_dependencies(drivers_tools_test hapticd-glove-sim hapticd-glove-probe)

# The libusb FTDI transport against an emulated device: needs umockdev and its preload wrapper.
pkg_check_modules(UMOCKDEV IMPORTED_TARGET umockdev-1.0)
find_program(UMOCKDEV_WRAPPER umockdev-wrapper)
if(UMOCKDEV_FOUND AND UMOCKDEV_WRAPPER)
  add_executable(drivers_usb_test usb_umockdev_test.cpp)
  target_link_libraries(drivers_usb_test PRIVATE hapticd::drivers hapticd::drivers_sim
    PkgConfig::UMOCKDEV GTest::gtest GTest::gtest_main Threads::Threads hapticd_warnings)
  add_test(NAME drivers_usb_test COMMAND ${UMOCKDEV_WRAPPER} $<TARGET_FILE:drivers_usb_test>)
  set_tests_properties(drivers_usb_test PROPERTIES TIMEOUT 90 LABELS integration)
  if("address" IN_LIST HAPTICD_SANITIZE)
    # umockdev-wrapper LD_PRELOADs libumockdev-preload ahead of the ASan runtime, which ASan
    # refuses by default; the order is harmless here (the preload only redirects /dev and /sys).
    set_tests_properties(drivers_usb_test PROPERTIES ENVIRONMENT "ASAN_OPTIONS=verify_asan_link_order=0:quarantine_size_mb=8")
  endif()
else()
  message(WARNING "umockdev (libumockdev-dev, umockdev-wrapper) not found: drivers_usb_test not built")
endif()

# Glove captures (hapticd-glove-probe --capture) replayed through the session and the parser.
hapticd_add_test(NAME drivers_captures_test
  SOURCES captures/replay_test.cpp
  LIBS hapticd::drivers hapticd::glove_capture nlohmann_json::nlohmann_json)
add_dependencies(drivers_captures_test hapticd-glove-probe)
