# drivers_sim: simulated glove and force devices, behind the same interfaces as the real ones.
hapticd_add_module(NAME drivers_sim
  SOURCES
    src/glove_sensor_model.cpp
    src/motion.cpp
    src/glove_protocol_sim.cpp
    src/glove_sim_server.cpp
    src/force_sim.cpp
  DEPS hapticd::hand_model hapticd::calibration hapticd::drivers
  LIBS Threads::Threads)
