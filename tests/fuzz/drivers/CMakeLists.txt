# The parser sources are compiled into the target itself so libFuzzer's coverage sees them.
hapticd_add_fuzzer(NAME fuzz_glove_parser
  SOURCES fuzz_glove_parser.cpp ${PROJECT_SOURCE_DIR}/drivers/src/cyberglove_protocol.cpp
  LIBS hapticd::hand_model)
target_include_directories(fuzz_glove_parser PRIVATE ${PROJECT_SOURCE_DIR}/drivers/include)

# The small strict INI loaders of config/: glove, pose and force-device profiles, wrist motions.
hapticd_add_fuzzer(NAME fuzz_profiles
  SOURCES fuzz_profiles.cpp
  LIBS hapticd::calibration hapticd::drivers hapticd::drivers_sim
  MUTATIONS 3000)
