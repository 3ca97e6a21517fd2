// Waits in tests that depend on how fast the code runs: longer in sanitizer builds, where the
// same work takes several times as long (ASan about 2x, TSan 5-15x). Bounds that are goals of the
// product (a fault to zero force within 10 ms, say) are not scaled; only "give it time" waits are.
#pragma once

#ifndef HAPTICD_TEST_TIME_SCALE
#define HAPTICD_TEST_TIME_SCALE 1
#endif

namespace hapticd::test {

inline constexpr int kTimeScale = HAPTICD_TEST_TIME_SCALE;

/// `d` in a release build, `d` times the sanitizer's slowdown in a sanitizer build.
template <class Duration>
constexpr Duration scaled(Duration d) {
  return d * kTimeScale;
}

}  // namespace hapticd::test
