hapticd_add_module(NAME hand_model
  SOURCES
    src/side.cpp
    src/sensors.cpp
    src/joints.cpp
    src/constraints.cpp
    src/projector.cpp
    src/kinematics.cpp
    src/links.cpp
  DEPS hapticd::common
  LIBS Eigen3::Eigen)
