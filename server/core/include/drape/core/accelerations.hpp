#pragma once
// The force model as one function: the acceleration of every particle of a cloth.

#include "drape/core/cloth.hpp"
#include "drape/core/types.hpp"

namespace drape {

// out (n x 3, m/s^2) = F(x, v) / m + g for every particle, where F sums the springs of all
// six families, the wind model and global damping (see lattice_kernel.hpp for the equations).
// Pins play no part: this is the free dynamics. Allocates its row buffers; the steppers use the
// same kernel with buffers allocated once.
void accelerations(const ClothModel& model, const Field3& x, const Field3& v, Field3& out);

}  // namespace drape
