// Forced into every test's C++ sources (tests/CMakeLists.txt, -include) before anything else:
// nlohmann::json's internal checks stay on in every build type. With NDEBUG (the release and
// sanitizer presets) JSON_ASSERT is assert and vanishes, and then a const json's operator[] on a
// key that is not there is undefined: stop 26's CI run read a "contacts" of size 1 from a viewer
// frame that had no contacts at all. Here that aborts the test, naming the check.
#pragma once

#include <cstdio>
#include <cstdlib>

#define JSON_ASSERT(x)                                                                 \
  ((x) ? static_cast<void>(0)                                                          \
       : (std::fprintf(stderr,                                                         \
                       "%s:%d: nlohmann::json check failed: %s (a const json read by " \
                       "operator[] at a key it does not have?)\n",                     \
                       __FILE__, __LINE__, #x),                                        \
          std::abort()))
