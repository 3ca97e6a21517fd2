# force_control: ideal contact forces, adaptation to the CyberForce / CyberGrasp limits,
# passivity, enable / ramp / fault-to-zero. See docs/FORCE_CONTROL.md.
hapticd_add_module(NAME force_control
  SOURCES
    src/adaptation.cpp
    src/controller.cpp
    src/ideal.cpp
    src/limits.cpp
    src/passivity.cpp
    src/profiles.cpp
    src/settings.cpp
  DEPS hapticd::hand_model hapticd::drivers
  LIBS Eigen3::Eigen)
