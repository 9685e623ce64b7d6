#pragma once
// Checks that a cloth's elastic forces are the gradient of its elastic energy.

#include <gtest/gtest.h>

#include <cmath>

#include "drape/core/accelerations.hpp"
#include "measure.hpp"

namespace drape::test {

// At the shape x, at rest: m_p a = -dE/dx for every particle and component, by central
// differences of step eps (m), to a relative tolerance of 1e-6.
inline void expect_forces_are_the_energys_gradient(const ClothModel& m, const Field3& x, double eps) {
  const Field3 zero = Field3::Zero(x.rows(), 3);
  Field3 a;
  accelerations(m, x, zero, a);
  for (int p = 0; p < x.rows(); ++p) {
    for (int c = 0; c < 3; ++c) {
      Field3 plus = x, minus = x;
      plus(p, c) += eps;
      minus(p, c) -= eps;
      const double gradient = (detail::energy(m, plus, zero).elastic - detail::energy(m, minus, zero).elastic) / (2.0 * eps);
      ASSERT_NEAR(m.particle_mass(p) * a(p, c), -gradient, 1e-6 * (1.0 + std::abs(gradient)))
          << "particle " << p << " component " << c;
    }
  }
}

}  // namespace drape::test
