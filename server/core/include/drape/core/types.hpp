#pragma once
// Basic numeric types of the simulation core.

#include <Eigen/Dense>

namespace drape {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

constexpr double kPi = 3.14159265358979323846;

// A per-particle 3-vector field stored as structure of arrays: an (n x 3) column-major array,
// so column c holds component c of every particle contiguously. Particle (i, j) of a cloth
// lattice is row p = j * nx + i.
using Field3 = Eigen::Array<double, Eigen::Dynamic, 3, Eigen::ColMajor>;

}  // namespace drape
