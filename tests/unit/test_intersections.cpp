// The exact intersection check that the contact tests rely on, on constructed cases first:
// crossing, touching, coplanar, degenerate and shared-particle triangles.

#include <gtest/gtest.h>

#include <cmath>

#include "intersections.hpp"

namespace drape {
namespace {

const Vec3 kA(0, 0, 0), kB(1, 0, 0), kC(0, 1, 0);  // a triangle in the plane z = 0

TEST(Intersections, CrossingTrianglesMeet) {
  EXPECT_TRUE(triangles_intersect(kA, kB, kC, {0.25, 0.25, -1}, {0.25, 0.25, 1}, {2, 2, 0}));
  // The same piercing triangle moved past the first one's edge x + y = 1.
  EXPECT_FALSE(triangles_intersect(kA, kB, kC, {0.75, 0.75, -1}, {0.75, 0.75, 1}, {2, 2, 0}));
}

TEST(Intersections, TouchingCountsAndAnyGapDoesNot) {
  // A corner exactly on the face, then lifted by the smallest step a double allows.
  EXPECT_TRUE(triangles_intersect(kA, kB, kC, {0.25, 0.25, 0}, {0.3, 0.25, 1}, {0.25, 0.3, 1}));
  const double up = std::nextafter(0.0, 1.0);
  EXPECT_FALSE(triangles_intersect(kA, kB, kC, {0.25, 0.25, up}, {0.3, 0.25, 1}, {0.25, 0.3, 1}));
  // Edge on edge: the second triangle's edge crosses the first's edge AB at (0.5, 0, 0).
  EXPECT_TRUE(triangles_intersect(kA, kB, kC, {0.5, -0.5, 0}, {0.5, 0.5, 0}, {0.5, 0, 1}));
  // A near miss that rounding would call a hit: 1e-17 below AB, which lies on y = 0.
  EXPECT_FALSE(triangles_intersect(kA, kB, kC, {0.5, -1e-17, 0}, {0.5, -1e-17, 1}, {0.6, -1.0, 0}));
}

TEST(Intersections, CoplanarTrianglesMeetOnlyWhereTheyOverlap) {
  EXPECT_TRUE(triangles_intersect(kA, kB, kC, {0.2, 0.2, 0}, {2, 0.2, 0}, {0.2, 2, 0}));
  EXPECT_FALSE(triangles_intersect(kA, kB, kC, {0.6, 0.6, 0}, {2, 0.6, 0}, {0.6, 2, 0}));
  EXPECT_TRUE(triangles_intersect(kA, kB, kC, {0.5, 0.5, 0}, {2, 0.5, 0}, {0.5, 2, 0}));  // a corner on BC
}

TEST(Intersections, DegenerateSliversAreSegmentsOrPoints) {
  // Three collinear corners: the segment from (0.2, 0.2, -1) to (0.2, 0.2, 1) pierces the face.
  EXPECT_TRUE(triangles_intersect(kA, kB, kC, {0.2, 0.2, -1}, {0.2, 0.2, 0.5}, {0.2, 0.2, 1}));
  EXPECT_FALSE(triangles_intersect(kA, kB, kC, {0.2, 0.2, 0.1}, {0.2, 0.2, 0.5}, {0.2, 0.2, 1}));
  // A triangle collapsed to a point, on the face and off it.
  const Vec3 on(0.1, 0.1, 0), off(0.1, 0.1, 1e-9);
  EXPECT_TRUE(triangles_intersect(kA, kB, kC, on, on, on));
  EXPECT_FALSE(triangles_intersect(kA, kB, kC, off, off, off));
}

// A flat nx x ny lattice in the plane y = height.
Field3 flat(int nx, int ny, double spacing, double height) {
  Field3 x(nx * ny, 3);
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) x.row(j * nx + i) << i * spacing, height, j * spacing;
  }
  return x;
}

TEST(Intersections, TrianglesSharingAParticleAreNotCounted) {
  // A flat lattice: neighbouring triangles touch along edges and at corners, and none counts.
  const Field3 x = flat(8, 8, 0.1, 0.0);
  const IntersectionReport flat_report = check_intersections({{&x, 8, 8, 0.01}});
  EXPECT_EQ(flat_report.intersecting_pairs, 0);
  // The nearest features that share no particle are a corner and its cell's far diagonal.
  EXPECT_TRUE(std::isinf(flat_report.min_distance_ratio));
  // Fold the last cell row back through the sheet: from row 6, lifted 5 cm, down to row 7 put
  // 5 cm below the sheet at z = 0.15, its triangles cross the plane at z = 0.375, in cell row 3.
  Field3 folded = x;
  for (int i = 0; i < 8; ++i) {
    folded(6 * 8 + i, 1) = 0.05;
    folded.row(7 * 8 + i) << i * 0.1, -0.05, 0.15;
  }
  EXPECT_GT(check_intersections({{&folded, 8, 8, 0.01}}).intersecting_pairs, 0);
}

TEST(Intersections, TwoSheetsAreCheckedAgainstEachOtherWithTheirThickness) {
  const Field3 lower = flat(6, 6, 0.1, 0.0);
  const Field3 upper = flat(6, 6, 0.1, 0.004);  // 4 mm above; thicknesses 6 and 10 mm: mean 8 mm
  const IntersectionReport apart = check_intersections({{&lower, 6, 6, 0.006}, {&upper, 6, 6, 0.010}});
  EXPECT_EQ(apart.intersecting_pairs, 0);
  EXPECT_NEAR(apart.min_distance_ratio, 0.5, 1e-12);
  EXPECT_GT(apart.near_pairs, 0);
  // Farther than the thickness but within twice it: the distance is reported, no pair is near.
  const Field3 resting = flat(6, 6, 0.1, 0.012);
  const IntersectionReport above = check_intersections({{&lower, 6, 6, 0.006}, {&resting, 6, 6, 0.010}});
  EXPECT_NEAR(above.min_distance_ratio, 1.5, 1e-12);
  EXPECT_EQ(above.near_pairs, 0);
  const Field3 far = flat(6, 6, 0.1, 0.017);  // beyond twice the thickness: none
  EXPECT_TRUE(std::isinf(check_intersections({{&lower, 6, 6, 0.006}, {&far, 6, 6, 0.010}}).min_distance_ratio));
  const Field3 through = flat(6, 6, 0.1, 0.0);
  Field3 tilted = through;
  for (int p = 0; p < 36; ++p) tilted(p, 1) = tilted(p, 2) - 0.25;  // a sheet tilted through the other
  EXPECT_GT(check_intersections({{&through, 6, 6, 0.005}, {&tilted, 6, 6, 0.005}}).intersecting_pairs, 0);
}

}  // namespace
}  // namespace drape
