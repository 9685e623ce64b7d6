#pragma once
// The seam through which the core measures how long its parts take. The core reads no clock:
// the application passes a Clock (server/app/steady_clock.hpp); without one nothing is timed and
// every time reported is 0. A time is only ever reported, never used: no result depends on it.

namespace drape {

class Clock {
 public:
  virtual ~Clock() = default;
  // Seconds since some fixed moment, never decreasing.
  virtual double seconds() const = 0;
};

}  // namespace drape
