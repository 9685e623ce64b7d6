#include "shape.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "names.hpp"

namespace drape {
namespace {

using Point = Eigen::Vector2d;

constexpr detail::Named<ShapeKind> kShapeKinds[] = {
    {ShapeKind::disc, "disc"},
    {ShapeKind::ellipse, "ellipse"},
    {ShapeKind::polygon, "polygon"},
};
constexpr std::size_t kMostCorners = 1000;

// Points this close to an outline (relative to the lattice's size) count as on it: a lattice
// point that lands on a disc's edge by construction is not lost to rounding.
constexpr double kOnOutline = 1e-9;

Point center_of(const ClothShape& s, double width, double height) {
  return s.center ? *s.center : Point(0.5 * width, 0.5 * height);
}

// z of (b - a) x (c - a): > 0 when a, b, c turn counter-clockwise.
double turn(const Point& a, const Point& b, const Point& c) {
  return (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
}

// Whether q lies on segment ab, within tolerance (m).
bool on_segment(const Point& a, const Point& b, const Point& q, double tolerance) {
  const Point ab = b - a;
  const double length2 = ab.squaredNorm();
  const double t = length2 > 0.0 ? std::clamp((q - a).dot(ab) / length2, 0.0, 1.0) : 0.0;
  return (a + t * ab - q).norm() <= tolerance;
}

// Whether the closed segments ab and cd meet (touching counts).
bool segments_meet(const Point& a, const Point& b, const Point& c, const Point& d, double tolerance) {
  const double d1 = turn(c, d, a), d2 = turn(c, d, b), d3 = turn(a, b, c), d4 = turn(a, b, d);
  if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0))) return true;
  return on_segment(c, d, a, tolerance) || on_segment(c, d, b, tolerance) || on_segment(a, b, c, tolerance) ||
         on_segment(a, b, d, tolerance);
}

// Which lattice points (i cell_u, j cell_v) lie inside (or on) the outline: entry j nx + i.
// A disc or an ellipse tests each point. A polygon is filled row by row (a scanline): on the line
// t = j cell_v its edges cross at the points x_k, and the points between the first and second
// crossing, the third and fourth, ... are inside (crossings counted half-open in t, so that a
// corner on the line counts once); the points within tolerance of an edge that meets the line
// (an edge along it covers a range) are on the outline, and inside too. O(corners x rows +
// points), not O(corners x points).
std::vector<char> inside_points(const ClothShape& s, int nx, int ny, double cell_u, double cell_v, double tolerance) {
  const double width = cell_u * (nx - 1), height = cell_v * (ny - 1);
  std::vector<char> in(static_cast<std::size_t>(nx) * ny, 0);
  if (s.kind != ShapeKind::polygon) {
    const Point center = center_of(s, width, height);
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        const Point q = Point(i * cell_u, j * cell_v) - center;
        const bool inside = s.kind == ShapeKind::disc
                                ? q.norm() <= s.radius + tolerance
                                : q.cwiseQuotient(s.radii).norm() <= 1.0 + tolerance / s.radii.minCoeff();
        in[static_cast<std::size_t>(j) * nx + i] = inside;
      }
    }
    return in;
  }
  // Marks the points of row j with x in [lo, hi] (m).
  const auto mark = [&](int j, double lo, double hi) {
    const int i0 = std::max(0, static_cast<int>(std::ceil((lo - tolerance) / cell_u)));
    const int i1 = std::min(nx - 1, static_cast<int>(std::floor((hi + tolerance) / cell_u)));
    for (int i = i0; i <= i1; ++i) in[static_cast<std::size_t>(j) * nx + i] = 1;
  };
  const std::size_t n = s.points.size();
  std::vector<double> crossings;
  for (int j = 0; j < ny; ++j) {
    const double t = j * cell_v;
    crossings.clear();
    for (std::size_t k = 0, l = n - 1; k < n; l = k++) {
      const Point& a = s.points[k];
      const Point& b = s.points[l];
      if ((a.y() > t) != (b.y() > t)) crossings.push_back(a.x() + (t - a.y()) * (b.x() - a.x()) / (b.y() - a.y()));
      // On the outline: the part of edge ab within tolerance of the line.
      if (std::min(a.y(), b.y()) - tolerance <= t && t <= std::max(a.y(), b.y()) + tolerance) {
        if (std::abs(b.y() - a.y()) <= tolerance) {
          mark(j, std::min(a.x(), b.x()), std::max(a.x(), b.x()));
        } else {
          const double at = std::clamp((t - a.y()) / (b.y() - a.y()), 0.0, 1.0);
          const double x = a.x() + at * (b.x() - a.x());
          mark(j, x, x);
        }
      }
    }
    std::sort(crossings.begin(), crossings.end());
    for (std::size_t k = 0; k + 1 < crossings.size(); k += 2) mark(j, crossings[k], crossings[k + 1]);
  }
  return in;
}

}  // namespace

std::string_view shape_kind_name(ShapeKind kind) { return detail::name_of(kShapeKinds, kind); }
std::optional<ShapeKind> parse_shape_kind(std::string_view name) { return detail::value_of(kShapeKinds, name); }

namespace detail {

std::string validate_shape(const ClothShape& s, double width, double height) {
  std::ostringstream out;
  const double tolerance = kOnOutline * std::max(width, height);
  // The outline's bounding box must lie within the lattice's [0, width] x [0, height].
  const auto fits = [&](const Point& lo, const Point& hi) {
    return lo.x() >= -tolerance && lo.y() >= -tolerance && hi.x() <= width + tolerance && hi.y() <= height + tolerance;
  };
  const auto lattice = [&] {
    std::ostringstream l;
    l << "the lattice's " << width << " x " << height << " m";
    return l.str();
  };
  // Members of another kind of outline are refused rather than ignored.
  if (s.kind != ShapeKind::disc && s.radius != 0.0) return "shape.radius: only a disc has a radius";
  if (s.kind != ShapeKind::ellipse && !s.radii.isZero()) return "shape.radii: only an ellipse has radii";
  if (s.kind != ShapeKind::polygon && !s.points.empty()) return "shape.points: only a polygon has points";
  if (s.kind == ShapeKind::polygon && s.center) return "shape.center: a polygon has no center (its points place it)";
  if (s.kind != ShapeKind::polygon) {
    const Point c = center_of(s, width, height);
    if (!c.allFinite()) return "shape.center must be two finite numbers (m)";
    if (s.kind == ShapeKind::disc) {
      if (!(std::isfinite(s.radius) && s.radius > 0.0)) return "shape.radius must be a finite number > 0 m";
      if (!fits(c.array() - s.radius, c.array() + s.radius)) {
        out << "shape.radius: a disc of radius " << s.radius << " m at (" << c.x() << ", " << c.y()
            << ") m does not fit in " << lattice();
      }
    } else {
      if (!(s.radii.allFinite() && (s.radii.array() > 0.0).all())) {
        return "shape.radii must be two finite numbers > 0 m";
      }
      if (!fits(c - s.radii, c + s.radii)) {
        out << "shape.radii: an ellipse of semi-axes " << s.radii.x() << " x " << s.radii.y() << " m at (" << c.x()
            << ", " << c.y() << ") m does not fit in " << lattice();
      }
    }
    return out.str();
  }
  const std::size_t n = s.points.size();
  if (n < 3 || n > kMostCorners) {
    out << "shape.points must hold 3 to " << kMostCorners << " corners, got " << n;
    return out.str();
  }
  for (std::size_t k = 0; k < n; ++k) {
    if (!s.points[k].allFinite() || !fits(s.points[k], s.points[k])) {
      out << "shape.points[" << k << "] must lie within " << lattice()
          << " ([0, width] x [0, height] from particle (0, 0))";
      return out.str();
    }
  }
  // Simple: no two edges meet but neighbours at their shared corner (and a zero-length edge is a
  // repeated corner, refused too).
  for (std::size_t a = 0; a < n; ++a) {
    const Point& p0 = s.points[a];
    const Point& p1 = s.points[(a + 1) % n];
    if ((p1 - p0).norm() <= tolerance) {
      out << "shape.points[" << a << "] and [" << (a + 1) % n << "] are the same corner";
      return out.str();
    }
    for (std::size_t b = a + 1; b < n; ++b) {
      const bool next = b == a + 1, wraps = a == 0 && b == n - 1;
      const Point& q0 = s.points[b];
      const Point& q1 = s.points[(b + 1) % n];
      if (next || wraps) {
        // Neighbours share one corner; they meet elsewhere only if they fold back along a line.
        const Point& shared = next ? p1 : p0;
        const Point& far_a = next ? p0 : p1;
        const Point& far_b = next ? q1 : q0;
        const bool folds_back = std::abs(turn(shared, far_a, far_b)) <= tolerance * (far_a - shared).norm() &&
                                (far_a - shared).dot(far_b - shared) > 0.0;
        if (!folds_back) continue;
      } else if (!segments_meet(p0, p1, q0, q1, tolerance)) {
        continue;
      }
      out << "shape.points: the outline crosses itself (edges " << a << "-" << (a + 1) % n << " and " << b << "-"
          << (b + 1) % n << " meet)";
      return out.str();
    }
  }
  return out.str();
}

std::vector<char> kept_cells(const ClothShape& s, int nx, int ny, double cell_u, double cell_v) {
  const double tolerance = kOnOutline * std::max(cell_u * (nx - 1), cell_v * (ny - 1));
  const std::vector<char> in = inside_points(s, nx, ny, cell_u, cell_v, tolerance);
  std::vector<char> cells(in.size(), 0);
  for (int j = 0; j + 1 < ny; ++j) {
    for (int i = 0; i + 1 < nx; ++i) {
      const std::size_t a = static_cast<std::size_t>(j) * nx + i;
      cells[a] = in[a] && in[a + 1] && in[a + nx] && in[a + nx + 1];
    }
  }
  return cells;
}

std::string validate_cut(const ClothShape& s, int nx, int ny, double cell_u, double cell_v) {
  const std::vector<char> cells = kept_cells(s, nx, ny, cell_u, cell_v);
  const auto kept = [&](int i, int j) {
    return i >= 0 && j >= 0 && i < nx - 1 && j < ny - 1 && cells[static_cast<std::size_t>(j) * nx + i];
  };
  std::ostringstream out;
  // Two cells that share a corner particle and no edge, the other two cells there missing.
  for (int j = 1; j + 1 < ny; ++j) {
    for (int i = 1; i + 1 < nx; ++i) {
      const bool lower_left = kept(i - 1, j - 1), lower_right = kept(i, j - 1);
      const bool upper_left = kept(i - 1, j), upper_right = kept(i, j);
      if ((lower_left && upper_right && !lower_right && !upper_left) ||
          (lower_right && upper_left && !lower_left && !upper_right)) {
        out << "shape: the outline's cells meet only at a corner, at particle (" << i << ", " << j
            << "): a cut cloth's cells must join along their edges";
        return out.str();
      }
    }
  }
  // One piece: a flood fill over edge neighbours from the first kept cell reaches them all.
  const int total = static_cast<int>(std::count(cells.begin(), cells.end(), 1));
  const auto first = std::find(cells.begin(), cells.end(), 1);
  std::vector<char> reached(cells.size(), 0);
  std::vector<std::pair<int, int>> todo;
  if (first != cells.end()) {
    const int k = static_cast<int>(first - cells.begin());
    todo.emplace_back(k % nx, k / nx);
    reached[static_cast<std::size_t>(k)] = 1;
  }
  int filled = 0;
  while (!todo.empty()) {
    const auto [ci, cj] = todo.back();
    todo.pop_back();
    ++filled;
    for (const auto& [di, dj] : {std::pair{1, 0}, std::pair{-1, 0}, std::pair{0, 1}, std::pair{0, -1}}) {
      const int a = ci + di, b = cj + dj;
      if (!kept(a, b) || reached[static_cast<std::size_t>(b) * nx + a]) continue;
      reached[static_cast<std::size_t>(b) * nx + a] = 1;
      todo.emplace_back(a, b);
    }
  }
  if (total == 0) {
    out << "shape: the outline holds no whole cell of the " << nx << " x " << ny
        << " lattice (a cut cloth keeps the cells whose four corners lie inside it)";
  } else if (filled < total) {
    out << "shape: the outline keeps cells of the lattice in more than one piece (" << filled << " of " << total
        << " cells joined to the first): a cut cloth must be one piece";
  }
  return out.str();
}

// Entry (i, j) of a per-particle array of an nx-wide lattice, 0 outside it.
struct LatticeAt {
  int nx, ny;
  double operator()(const std::vector<double>& a, int i, int j) const {
    return i >= 0 && j >= 0 && i < nx && j < ny ? a[j * nx + i] : 0.0;
  }
};

std::shared_ptr<const LatticeCut> cut_lattice(const ClothShape& s, int nx, int ny, double cell_u, double cell_v) {
  auto cut = std::make_shared<LatticeCut>();
  const int n = nx * ny;
  const std::vector<char> kept = kept_cells(s, nx, ny, cell_u, cell_v);
  const LatticeAt at{nx, ny};
  cut->cell.assign(kept.begin(), kept.end());
  const std::vector<double>& cell = cut->cell;
  cut->particle.assign(n, 0.0);
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const bool held = at(cell, i, j) + at(cell, i - 1, j) + at(cell, i, j - 1) + at(cell, i - 1, j - 1) > 0.0;
      cut->particle[j * nx + i] = held ? 1.0 : 0.0;
      (held ? cut->vertices : cut->absent).push_back(j * nx + i);
    }
  }
  return cut;
}

std::shared_ptr<const LatticeWeights> lattice_weights(const LatticeCut* cut, int nx, int ny, bool lumped) {
  auto w = std::make_shared<LatticeWeights>();
  const int n = nx * ny;
  const LatticeAt at{nx, ny};
  // Kept cells: the cut's, or every cell of the rectangle.
  std::vector<double> whole;
  if (!cut) {
    whole.assign(n, 0.0);
    for (int j = 0; j + 1 < ny; ++j) std::fill_n(whole.begin() + j * nx, nx - 1, 1.0);
  }
  const std::vector<double>& cell = cut ? cut->cell : whole;
  // The families in make_cloth_model's order: structural u, v; shear (1, 1), (-1, 1); flex u, v.
  std::array<std::vector<double>, kSpringFamilies>& spring = w->spring;
  for (auto& f : spring) f.assign(n, 0.0);
  w->share.assign(n, 0.0);
  w->inverse_share.assign(n, 0.0);
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const int p = j * nx + i;
      // The cells above-right, below-right and above-left of p, and how many around it are kept.
      const double above = at(cell, i, j), below = at(cell, i, j - 1), left = at(cell, i - 1, j);
      const double cells = above + below + left + at(cell, i - 1, j - 1);
      spring[2][p] = above;  // (i, j)-(i+1, j+1)
      spring[3][p] = left;   // (i, j)-(i-1, j+1)
      if (lumped) {
        spring[0][p] = 0.5 * (above + below);  // (i, j)-(i+1, j): half a strip per kept cell beside it
        spring[1][p] = 0.5 * (above + left);   // (i, j)-(i, j+1)
        // (i, j)-(i+2, j): half a strip on each side where both cells it crosses are kept
        spring[4][p] = 0.5 * (above * at(cell, i + 1, j) + below * at(cell, i + 1, j - 1));
        spring[5][p] = 0.5 * (above * at(cell, i, j + 1) + left * at(cell, i - 1, j + 1));  // (i, j)-(i, j+2)
        w->share[p] = 0.25 * cells;
      } else {
        spring[0][p] = std::max(above, below);
        spring[1][p] = std::max(above, left);
        w->share[p] = cells > 0.0 ? 1.0 : 0.0;
      }
      w->inverse_share[p] = w->share[p] > 0.0 ? 1.0 / w->share[p] : 0.0;
    }
  }
  if (!lumped) {  // tiles: a flex spring or triple is kept if both structural springs it spans are
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        const int p = j * nx + i;
        spring[4][p] = at(spring[0], i, j) * at(spring[0], i + 1, j);
        spring[5][p] = at(spring[1], i, j) * at(spring[1], i, j + 1);
      }
    }
  }
  w->bending = {spring[4], spring[5]};
  return w;
}

}  // namespace detail
}  // namespace drape
