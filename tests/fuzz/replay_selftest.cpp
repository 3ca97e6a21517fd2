// The replay harness's own test: a target with a planted bug (it aborts when its input holds
// "nan") that the seed corpus does not trigger and the mutator must reach. tests/fuzz/CMakeLists
// runs it expecting the crash report that names the mutation and how to reproduce it.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view s(reinterpret_cast<const char*>(data), size);
  if (s.find("nan") != std::string_view::npos) std::abort();
  return 0;
}
