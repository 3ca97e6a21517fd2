hapticd_add_test(NAME common_test
  SOURCES ini_test.cpp text_test.cpp names_test.cpp unique_fd_test.cpp
  LIBS hapticd::common)
