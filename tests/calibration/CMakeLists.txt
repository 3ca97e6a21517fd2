hapticd_add_test(NAME calibration_test
  SOURCES deadband_test.cpp apply_test.cpp profiles_test.cpp capture_test.cpp solver_test.cpp calibration_file_test.cpp
  LIBS hapticd::calibration hapticd::test_support)
# The strict INI reader is private to the module; its test reaches into the module's src/.
target_include_directories(calibration_test PRIVATE ${PROJECT_SOURCE_DIR}/calibration/src)

# The calibration tools, run as processes.
hapticd_add_test(NAME calib_tools_test
  SOURCES calib_eval_test.cpp calibrate_e2e_test.cpp calibrate_device_test.cpp
    feasible_sampler_test.cpp fingertip_test.cpp calibrate_import_test.cpp
  LIBS hapticd::calib_sim hapticd::drivers_sim nlohmann_json::nlohmann_json
  LABELS tool
  TIMEOUT 300)
add_dependencies(calib_tools_test hapticd-calib-eval hapticd-calibrate)

# hapticd-calibrate adjust on a pty, in real time (about 15 s of wall time, most of it waiting
# for the simulated hand and the once-a-second angle).
hapticd_add_test(NAME calib_adjust_test
  SOURCES calibrate_adjust_test.cpp
  LIBS hapticd::calibration
  LABELS tool
  TIMEOUT 120)
add_dependencies(calib_adjust_test hapticd-calibrate)

# The tool as a blind user hears it, in real time: a glove on a pty, a stand-in espeak-ng that
# takes as long as the real voice, a person who moves only after hearing each instruction. Two
# runs (about 75 s and 45 s of wall time, most of it sleeping): the reaction-time sweep runs in
# sample time in calib_tools_test instead, where it costs a few seconds.
hapticd_add_test(NAME calib_voice_test
  SOURCES calibrate_voice_test.cpp
  LIBS hapticd::calibration hapticd::drivers_sim
  LABELS tool
  TIMEOUT 400)
add_dependencies(calib_voice_test hapticd-calibrate)
