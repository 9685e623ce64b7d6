// The broad phase's flat-patch test: a patch whose triangles' normals stay within a cone for the
// whole step, not only at its two ends, is flat.
#include <gtest/gtest.h>

#include <cmath>

#include "patch_tree.hpp"

namespace drape::detail {
namespace {

// An n x n lattice of spacing 0.1 m in the plane z = 0 (its normals along +z), turned by
// `angle` about the z axis through its centre.
Field3 lattice(int n, double angle) {
  Field3 x(n * n, 3);
  const double centre = 0.05 * (n - 1), c = std::cos(angle), s = std::sin(angle);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const double u = 0.1 * i - centre, v = 0.1 * j - centre;
      x.row(j * n + i) << c * u - s * v, s * u + c * v, 0.0;
    }
  }
  return x;
}

bool every_leaf_flat(const PatchTree& tree) {
  for (std::size_t k = 0; k < tree.node_count(); ++k) {
    if (tree.node(static_cast<int>(k)).children == 0 && !tree.node(static_cast<int>(k)).cone.flat()) return false;
  }
  return true;
}

TEST(PatchTree, ALatticeTurningALittleInItsPlaneStaysFlat) {
  PatchTree tree;
  tree.build(9, 9);
  const Field3 x0 = lattice(9, 0.0), x1 = lattice(9, 0.3);
  EXPECT_TRUE(tree.stays_flat(x0, x1));
  tree.refit(x0, x1, 0.0);
  EXPECT_TRUE(every_leaf_flat(tree));
}

// Turned by half a turn in its own plane in one step, every triangle faces +z at both ends, but
// moving its corners along straight lines collapses it through zero area halfway, facing -z
// just before: the patch may fold onto itself in between and must be searched.
TEST(PatchTree, ALatticeTurnedHalfATurnInOneStepIsNotFlatBetweenItsEnds) {
  PatchTree tree;
  tree.build(9, 9);
  const Field3 x0 = lattice(9, 0.0), x1 = lattice(9, M_PI * 0.9);
  PatchTree ends;  // each end alone is flat
  ends.build(9, 9);
  EXPECT_TRUE(ends.stays_flat(x0, x0));
  ends.forget_end_cones();
  EXPECT_TRUE(ends.stays_flat(x1, x1));
  EXPECT_FALSE(tree.stays_flat(x0, x1));
  tree.refit(x0, x1, 0.0);
  EXPECT_FALSE(every_leaf_flat(tree));
}

}  // namespace
}  // namespace drape::detail
