#pragma once
// The core's clock (drape/core/clock.hpp) read from std::chrono::steady_clock.

#include <chrono>

#include "drape/core/clock.hpp"

namespace drape {

class SteadyClock final : public Clock {
 public:
  double seconds() const override {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  }
};

}  // namespace drape
