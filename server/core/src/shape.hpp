#pragma once
// Cloth shapes (ClothShape): which lattice particles an outline holds, the LatticeCut it
// leaves, and the weights (LatticeWeights) of the cloth that remains.

#include <memory>
#include <string>
#include <vector>

#include "drape/core/cloth.hpp"

namespace drape::detail {

// Empty if the shape is a valid outline within a lattice of width x height m, otherwise a reason
// naming the field (shape.radius, shape.points[k], ...).
std::string validate_shape(const ClothShape& shape, double width, double height);

// Which cells (i, j) of an nx x ny lattice of spacings (cell_u, cell_v) m a valid outline keeps:
// entry j nx + i, for i < nx - 1 and j < ny - 1 (the others 0).
std::vector<char> kept_cells(const ClothShape& shape, int nx, int ny, double cell_u, double cell_v);

// Empty if the cells a valid outline keeps make one cloth: at least one cell, all joined along
// their edges into one piece, and no two meeting only at a corner (a joint that would turn
// freely, and through which the flat-patch skip of self-contact could let two parts pass);
// otherwise a reason naming the field.
std::string validate_cut(const ClothShape& shape, int nx, int ny, double cell_u, double cell_v);

// The cut of an nx x ny lattice of spacings (cell_u, cell_v) m by a valid outline.
std::shared_ptr<const LatticeCut> cut_lattice(const ClothShape& shape, int nx, int ny, double cell_u, double cell_v);

// The weights (LatticeWeights) of an nx x ny lattice, cut (cut not null) or whole, lumped or of
// tiles.
std::shared_ptr<const LatticeWeights> lattice_weights(const LatticeCut* cut, int nx, int ny, bool lumped);

}  // namespace drape::detail
