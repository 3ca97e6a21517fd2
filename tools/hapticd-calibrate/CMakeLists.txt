find_package(CLI11 REQUIRED)
add_executable(hapticd-calibrate main.cpp walkthrough.cpp session.cpp import_export.cpp adjust.cpp
  prompter.cpp voice.cpp sim_source.cpp device_source.cpp
  daemon_source.cpp)
target_link_libraries(hapticd-calibrate PRIVATE hapticd::tools_common hapticd::calib_sim hapticd::drivers
  hapticd::daemon_dds hapticd::calibration CLI11::CLI11 hapticd_warnings)
target_compile_definitions(hapticd-calibrate PRIVATE HAPTICD_DEFAULT_CONFIG_DIR="${HAPTICD_DATA_DIR}")
