// Wall-clock stage timing [ms], for the per-stage figures benchmarks and `optikin bench` print.
#pragma once

#include <chrono>

namespace optikin {

using Clock = std::chrono::steady_clock;

// Milliseconds from t0 to now.
inline double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

}  // namespace optikin
