hapticd_add_test(NAME hand_model_test
  SOURCES sensors_test.cpp joints_test.cpp constraints_test.cpp projector_test.cpp side_test.cpp
    kinematics_test.cpp links_test.cpp
  LIBS hapticd::hand_model hapticd::test_support
  TIMEOUT 300)
