# calibration: gain/offset model, deadband filter, pose profiles, capture, solvers, files.
hapticd_add_module(NAME calibration
  SOURCES
    src/calibration.cpp
    src/profiles.cpp
    src/capture.cpp
    src/solver.cpp
    src/calibration_file.cpp
    src/imports.cpp
    src/opposition.cpp
  DEPS hapticd::hand_model)
