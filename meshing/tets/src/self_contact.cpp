#include "demfem/meshing/self_contact.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>

#include <fmt/format.h>

#include "demfem/common/error.hpp"

namespace demfem::meshing {
namespace {

using Vec3 = std::array<double, 3>;

Vec3 operator+(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
Vec3 operator-(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 operator*(double s, const Vec3& a) { return {s * a[0], s * a[1], s * a[2]}; }
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double norm(const Vec3& a) { return std::sqrt(dot(a, a)); }

// Relative tolerances. Coefficient roundoff of the coplanarity cubic is ~1e-15 of its Hadamard
// bound, so 1e-12 of it means "coplanar for every strain". Two primitives touch when they come
// within 1e-6 of their longest edge: far above the error of a root found to the last bit, far
// below any gap a mesh resolves.
constexpr double kCoplanarForEveryStrain = 1e-12;
constexpr double kTouch = 1e-6;

struct Motion {
  const std::vector<Vec3>& reference;
  const std::vector<Vec3>& displacement_per_unit_strain;
  Vec3 at(std::size_t vertex, double strain) const {
    return reference[vertex] + strain * displacement_per_unit_strain[vertex];
  }
};

// --- coplanarity cubic ---------------------------------------------------------------------

struct Cubic {
  std::array<double, 4> c{};  // c[0] + c[1] e + c[2] e^2 + c[3] e^3
  double operator()(double e) const { return c[0] + e * (c[1] + e * (c[2] + e * c[3])); }
};

struct Strains {
  std::array<double, 7> value{};  // per monotone piece a touch at its start and a sign change, + the end
  int count = 0;
  void add(double e) { value[static_cast<std::size_t>(count++)] = e; }
};

// Critical points of f in (0, strain_max), ascending: roots of f' = c1 + 2 c2 e + 3 c3 e^2 by the
// cancellation-free form of the quadratic formula (Press et al., Numerical Recipes §5.6). It
// covers the linear case c3 = 0 (then q = -2 c2 and the root is c1 / q); q = 0 leaves only e = 0.
Strains critical_points(const Cubic& f, double strain_max) {
  const double a = 3 * f.c[3], b = 2 * f.c[2], c = f.c[1];
  Strains roots;
  const double discriminant = b * b - 4 * a * c;
  if (discriminant < 0) return roots;
  const double q = -0.5 * (b + std::copysign(std::sqrt(discriminant), b));
  if (q == 0) return roots;
  for (double e : {c / q, a != 0 ? q / a : 0.0})
    if (e > 0 && e < strain_max) roots.add(e);
  if (roots.count == 2 && roots.value[0] > roots.value[1]) std::swap(roots.value[0], roots.value[1]);
  return roots;
}

// The root of f in (lo, hi), where f is monotone and changes sign, to the last bit by bisection.
double bisect(const Cubic& f, double lo, double hi, double f_lo) {
  for (;;) {
    const double mid = lo + 0.5 * (hi - lo);
    if (mid <= lo || mid >= hi) return hi;
    const double f_mid = f(mid);
    if (f_mid == 0) return mid;
    if ((f_mid > 0) == (f_lo > 0)) {
      lo = mid;
      f_lo = f_mid;
    } else {
      hi = mid;
    }
  }
}

// Strains in [0, strain_max] at which x[0..3] + e u[0..3] are coplanar, ascending:
// f(e) = det[p1 - p0, p2 - p0, p3 - p0]. Between consecutive critical points f is monotone, so
// each piece holds at most one sign change; a critical point (or end) where |f| is within the
// touching tolerance is a tangential root. Empty when the points are coplanar for every strain.
Strains coplanarity_strains(const std::array<Vec3, 4>& x, const std::array<Vec3, 4>& u, double strain_max) {
  const Vec3 a = x[1] - x[0], b = x[2] - x[0], c = x[3] - x[0];
  const Vec3 da = u[1] - u[0], db = u[2] - u[0], dc = u[3] - u[0];
  const Vec3 a_b = cross(a, b), mixed = cross(da, b) + cross(a, db), da_db = cross(da, db);
  const Cubic f{{dot(a_b, c), dot(mixed, c) + dot(a_b, dc), dot(da_db, c) + dot(mixed, dc), dot(da_db, dc)}};
  // |f| <= |a||b||c| at every strain, with each length at its larger end value (Hadamard).
  const auto longest_squared = [strain_max](const Vec3& v, const Vec3& dv) {
    return std::max(dot(v, v), dot(v + strain_max * dv, v + strain_max * dv));
  };
  const double bound = std::sqrt(longest_squared(a, da) * longest_squared(b, db) * longest_squared(c, dc));
  double coefficient_size = 0, power = 1;
  for (double coefficient : f.c) {
    coefficient_size += std::abs(coefficient) * power;
    power *= strain_max;
  }
  Strains strains;
  if (coefficient_size <= kCoplanarForEveryStrain * bound) return strains;

  const double touching = kTouch * bound;
  const Strains critical = critical_points(f, strain_max);
  std::array<double, 4> ends{0.0};
  std::size_t end_count = 1;
  for (int i = 0; i < critical.count; ++i) ends[end_count++] = critical.value[static_cast<std::size_t>(i)];
  ends[end_count++] = strain_max;
  double f_lo = f(ends[0]);
  for (std::size_t i = 0; i + 1 < end_count; ++i) {
    const double f_hi = f(ends[i + 1]);
    if (std::abs(f_lo) <= touching) strains.add(ends[i]);
    if ((f_lo < 0 && f_hi > 0) || (f_lo > 0 && f_hi < 0)) strains.add(bisect(f, ends[i], ends[i + 1], f_lo));
    f_lo = f_hi;
  }
  if (std::abs(f_lo) <= touching) strains.add(ends[end_count - 1]);
  return strains;
}

// --- closest points (Ericson, Real-Time Collision Detection, 2005, §5.1.5 and §5.1.9) --------

// Barycentric coordinates of the point of triangle abc closest to p.
Vec3 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return {1, 0, 0};
  const Vec3 bp = p - b;
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return {0, 1, 0};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return {1 - v, v, 0};
  }
  const Vec3 cp = p - c;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return {0, 0, 1};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return {1 - w, 0, w};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0, 1 - w, w};
  }
  const double denominator = va + vb + vc;
  if (!(denominator > 0)) return {1, 0, 0};  // collapsed triangle: its first vertex
  const double v = vb / denominator, w = vc / denominator;
  return {1 - v - w, v, w};
}

// Parameters (s, t) of the closest points p0 + s (p1 - p0) and q0 + t (q1 - q0) of two segments.
std::array<double, 2> closest_on_segments(const Vec3& p0, const Vec3& p1, const Vec3& q0, const Vec3& q1) {
  const Vec3 d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = dot(d1, d1), e = dot(d2, d2), f = dot(d2, r);
  if (a <= 0 && e <= 0) return {0, 0};
  if (a <= 0) return {0, std::clamp(f / e, 0.0, 1.0)};
  const double c = dot(d1, r);
  if (e <= 0) return {std::clamp(-c / a, 0.0, 1.0), 0};
  const double b = dot(d1, d2), denominator = a * e - b * b;
  double s = denominator > 0 ? std::clamp((b * f - c * e) / denominator, 0.0, 1.0) : 0.0;
  double t = (b * s + f) / e;
  if (t < 0) {
    t = 0;
    s = std::clamp(-c / a, 0.0, 1.0);
  } else if (t > 1) {
    t = 1;
    s = std::clamp((b - c) / a, 0.0, 1.0);
  }
  return {s, t};
}

// --- contacts ------------------------------------------------------------------------------

struct Edge {
  std::array<std::size_t, 2> vertices;
  std::size_t triangle;  // the lowest-numbered triangle that has this edge
};

// A candidate first contact; `first` and `second` are the vertex and the triangle, or the two
// edges (edge list indices). Ordered by strain, then kind and indices, so the minimum is unique.
struct Contact {
  double strain = std::numeric_limits<double>::infinity();
  SelfContact::Kind kind = SelfContact::Kind::kVertexTriangle;
  std::size_t first = 0, second = 0;
  std::array<Vec3, 2> reference_points{};
  Vec3 deformed_point{};
};

bool earlier(const Contact& a, const Contact& b) {
  return std::tie(a.strain, a.kind, a.first, a.second) < std::tie(b.strain, b.kind, b.first, b.second);
}

// The first strain at which the primitives on `vertices` touch: each coplanarity strain in turn,
// accepted when `touch(strain)` (the proximity check) fills the contact.
template <class Touch>
bool first_touch(const Motion& motion, const std::array<std::size_t, 4>& vertices, double strain_max, Touch touch) {
  std::array<Vec3, 4> x, u;
  for (std::size_t k = 0; k < 4; ++k) {
    x[k] = motion.reference[vertices[k]];
    u[k] = motion.displacement_per_unit_strain[vertices[k]];
  }
  const Strains strains = coplanarity_strains(x, u, strain_max);
  for (int i = 0; i < strains.count; ++i)
    if (touch(strains.value[static_cast<std::size_t>(i)])) return true;
  return false;
}

bool vertex_triangle_contact(const Motion& motion, std::size_t vertex, std::size_t triangle_index,
                             const std::array<std::size_t, 3>& triangle, double strain_max, Contact& contact) {
  const auto touch = [&](double strain) {
    const Vec3 p = motion.at(vertex, strain);
    const Vec3 a = motion.at(triangle[0], strain), b = motion.at(triangle[1], strain), c = motion.at(triangle[2], strain);
    const Vec3 w = closest_on_triangle(p, a, b, c);
    const Vec3 q = w[0] * a + w[1] * b + w[2] * c;
    const double longest_edge = std::max({norm(b - a), norm(c - b), norm(a - c)});
    if (norm(p - q) > kTouch * longest_edge) return false;
    const auto& x = motion.reference;
    contact = {strain, SelfContact::Kind::kVertexTriangle, vertex, triangle_index,
               {x[vertex], w[0] * x[triangle[0]] + w[1] * x[triangle[1]] + w[2] * x[triangle[2]]}, 0.5 * (p + q)};
    return true;
  };
  return first_touch(motion, {triangle[0], triangle[1], triangle[2], vertex}, strain_max, touch);
}

bool edge_edge_contact(const Motion& motion, std::size_t first_index, const Edge& first, std::size_t second_index,
                       const Edge& second, double strain_max, Contact& contact) {
  const auto touch = [&](double strain) {
    const Vec3 p0 = motion.at(first.vertices[0], strain), p1 = motion.at(first.vertices[1], strain);
    const Vec3 q0 = motion.at(second.vertices[0], strain), q1 = motion.at(second.vertices[1], strain);
    const auto [s, t] = closest_on_segments(p0, p1, q0, q1);
    const Vec3 p = p0 + s * (p1 - p0), q = q0 + t * (q1 - q0);
    if (norm(p - q) > kTouch * std::max(norm(p1 - p0), norm(q1 - q0))) return false;
    const auto& x = motion.reference;
    const auto on = [&x](const Edge& edge, double along) {
      return x[edge.vertices[0]] + along * (x[edge.vertices[1]] - x[edge.vertices[0]]);
    };
    contact = {strain, SelfContact::Kind::kEdgeEdge, first_index, second_index, {on(first, s), on(second, t)}, 0.5 * (p + q)};
    return true;
  };
  return first_touch(motion, {first.vertices[0], first.vertices[1], second.vertices[0], second.vertices[1]}, strain_max,
                     touch);
}

// --- broad phase ---------------------------------------------------------------------------

Box swept_box(const Motion& motion, const std::size_t* vertices, std::size_t count, double strain_max) {
  Box box{motion.reference[vertices[0]], motion.reference[vertices[0]]};
  for (std::size_t k = 0; k < count; ++k)
    for (double strain : {0.0, strain_max}) {
      const Vec3 p = motion.at(vertices[k], strain);
      for (int axis = 0; axis < 3; ++axis) {
        box.lo[axis] = std::min(box.lo[axis], p[axis]);
        box.hi[axis] = std::max(box.hi[axis], p[axis]);
      }
    }
  return box;
}

bool overlap(const Box& a, const Box& b) {
  for (int axis = 0; axis < 3; ++axis)
    if (a.hi[axis] < b.lo[axis] || b.hi[axis] < a.lo[axis]) return false;
  return true;
}

// Uniform grid of boxes (Ericson 2005, §7.1). A box is listed in every cell it overlaps; an
// overlapping pair is reported only from the cell that holds the low corner of the two boxes'
// intersection, so exactly once and without a visited set.
class BoxGrid {
 public:
  explicit BoxGrid(std::vector<Box> boxes) : boxes_(std::move(boxes)) {
    if (boxes_.empty()) return;
    Box all = boxes_[0];
    Vec3 mean_extent{0, 0, 0};
    for (const Box& box : boxes_)
      for (std::size_t axis = 0; axis < 3; ++axis) {
        all.lo[axis] = std::min(all.lo[axis], box.lo[axis]);
        all.hi[axis] = std::max(all.hi[axis], box.hi[axis]);
        mean_extent[axis] += box.extent(static_cast<int>(axis)) / static_cast<double>(boxes_.size());
      }
    origin_ = all.lo;
    // Cells shaped like the mean box (swept boxes are long along the loading axis) keep both the
    // cells per box and the boxes per cell small; at most ~4 cells per box bound the memory.
    const double largest = std::max({mean_extent[0], mean_extent[1], mean_extent[2]});
    for (std::size_t axis = 0; axis < 3; ++axis)
      cell_size_[axis] = largest > 0 ? std::max(mean_extent[axis], 1e-3 * largest) : 1.0;
    const double max_cells = 4.0 * static_cast<double>(boxes_.size()) + 64;
    for (;;) {
      double cells = 1;
      for (std::size_t axis = 0; axis < 3; ++axis) {
        const double count = std::ceil(all.extent(static_cast<int>(axis)) / cell_size_[axis]);
        dims_[axis] = static_cast<std::size_t>(std::clamp(count, 1.0, max_cells));
        cells *= static_cast<double>(dims_[axis]);
      }
      if (cells <= max_cells) break;
      for (double& size : cell_size_) size *= 1.25;
    }
    low_cell_.reserve(boxes_.size());
    for (const Box& box : boxes_) low_cell_.push_back(cell_of(box.lo));
    cell_start_.assign(dims_[0] * dims_[1] * dims_[2] + 1, 0);
    for_each_cell_of_each_box([this](std::size_t, std::size_t cell) { ++cell_start_[cell + 1]; });
    for (std::size_t cell = 1; cell < cell_start_.size(); ++cell) cell_start_[cell] += cell_start_[cell - 1];
    cell_items_.resize(cell_start_.back());
    std::vector<std::size_t> next(cell_start_.begin(), cell_start_.end() - 1);
    for_each_cell_of_each_box([this, &next](std::size_t item, std::size_t cell) { cell_items_[next[cell]++] = item; });
  }

  const Box& box(std::size_t item) const { return boxes_[item]; }

  /// Calls visit(item) once for every box that overlaps `query`.
  template <class Visit>
  void visit_overlapping(const Box& query, Visit visit) const {
    if (boxes_.empty()) return;
    const auto lo = cell_of(query.lo), hi = cell_of(query.hi);
    for (std::size_t k = lo[2]; k <= hi[2]; ++k)
      for (std::size_t j = lo[1]; j <= hi[1]; ++j)
        for (std::size_t i = lo[0]; i <= hi[0]; ++i) {
          const std::size_t cell = index({i, j, k});
          for (std::size_t n = cell_start_[cell]; n < cell_start_[cell + 1]; ++n) {
            // The cell of the low corner max(query.lo, box.lo) is the larger of the two low
            // cells on each axis (cell_of is monotone).
            const std::size_t item = cell_items_[n];
            const auto& item_lo = low_cell_[item];
            if (std::max(lo[0], item_lo[0]) == i && std::max(lo[1], item_lo[1]) == j && std::max(lo[2], item_lo[2]) == k &&
                overlap(query, boxes_[item]))
              visit(item);
          }
        }
  }

 private:
  std::array<std::size_t, 3> cell_of(const Vec3& p) const {
    std::array<std::size_t, 3> cell{};
    for (int axis = 0; axis < 3; ++axis) {
      const double position = std::floor((p[axis] - origin_[axis]) / cell_size_[axis]);
      cell[axis] = static_cast<std::size_t>(std::clamp(position, 0.0, static_cast<double>(dims_[axis] - 1)));
    }
    return cell;
  }
  std::size_t index(const std::array<std::size_t, 3>& cell) const { return (cell[2] * dims_[1] + cell[1]) * dims_[0] + cell[0]; }

  template <class Use>
  void for_each_cell_of_each_box(Use use) const {
    for (std::size_t item = 0; item < boxes_.size(); ++item) {
      const auto& lo = low_cell_[item];
      const auto hi = cell_of(boxes_[item].hi);
      for (std::size_t k = lo[2]; k <= hi[2]; ++k)
        for (std::size_t j = lo[1]; j <= hi[1]; ++j)
          for (std::size_t i = lo[0]; i <= hi[0]; ++i) use(item, index({i, j, k}));
    }
  }

  std::vector<Box> boxes_;
  Vec3 origin_{};
  Vec3 cell_size_{1, 1, 1};
  std::array<std::size_t, 3> dims_{1, 1, 1};
  std::vector<std::array<std::size_t, 3>> low_cell_;
  std::vector<std::size_t> cell_start_, cell_items_;
};

// The unique edges of the surface, ordered by their vertices.
std::vector<Edge> surface_edges(const std::vector<std::array<std::size_t, 3>>& triangles) {
  std::vector<Edge> edges;
  edges.reserve(3 * triangles.size());
  for (std::size_t t = 0; t < triangles.size(); ++t)
    for (int k = 0; k < 3; ++k) {
      const std::size_t a = triangles[t][static_cast<std::size_t>(k)], b = triangles[t][static_cast<std::size_t>((k + 1) % 3)];
      edges.push_back({{std::min(a, b), std::max(a, b)}, t});
    }
  std::sort(edges.begin(), edges.end(), [](const Edge& a, const Edge& b) {
    return std::tie(a.vertices, a.triangle) < std::tie(b.vertices, b.triangle);
  });
  edges.erase(std::unique(edges.begin(), edges.end(), [](const Edge& a, const Edge& b) { return a.vertices == b.vertices; }),
              edges.end());
  return edges;
}

bool has_vertex(const std::array<std::size_t, 3>& triangle, std::size_t vertex) {
  return std::find(triangle.begin(), triangle.end(), vertex) != triangle.end();
}

// Runs test(query, best) for every query in parallel and keeps the earliest contact. Each query
// is tested on its own and the minimum is order-independent, so the thread count does not matter.
template <class Test>
void earliest_over(std::size_t queries, Contact& best, Test test) {
  const auto count = static_cast<std::ptrdiff_t>(queries);
#pragma omp parallel
  {
    Contact thread_best;
#pragma omp for schedule(dynamic, 256) nowait
    for (std::ptrdiff_t q = 0; q < count; ++q) test(static_cast<std::size_t>(q), thread_best);
#pragma omp critical(demfem_self_contact)
    if (earlier(thread_best, best)) best = thread_best;
  }
}

void check_input(const BoundarySurface& surface, const std::vector<Vec3>& positions, const std::vector<Vec3>& displacement,
                 double strain_max) {
  require_positive("self-contact strain_max", strain_max);
  const std::size_t n = surface.mesh_vertices.size();
  if (positions.size() != n || displacement.size() != n)
    throw InputError(fmt::format("self-contact: {} surface vertices but {} positions and {} displacements", n,
                                 positions.size(), displacement.size()));
  for (const auto& triangle : surface.triangles)
    for (std::size_t v : triangle)
      if (v >= n) throw InputError(fmt::format("self-contact: a triangle refers to surface vertex {} of {}", v, n));
  for (std::size_t v = 0; v < n; ++v)
    for (int axis = 0; axis < 3; ++axis)
      if (!std::isfinite(positions[v][axis]) || !std::isfinite(displacement[v][axis]))
        throw InputError(fmt::format("self-contact: surface vertex {} has a non-finite position or displacement", v));
}

}  // namespace

BoundarySurface boundary_surface(const TetMesh& mesh) {
  // classify_boundary finds the faces of exactly one tet, already outward oriented; its boundary
  // ids (tolerance 0) are not needed here.
  const std::vector<BoundaryTriangle> boundary = classify_boundary(mesh, 0.0);
  constexpr std::size_t kNotOnSurface = std::numeric_limits<std::size_t>::max();
  std::vector<std::size_t> surface_index(mesh.vertices.size(), kNotOnSurface);
  for (const auto& triangle : boundary)
    for (std::size_t v : triangle.vertices) surface_index[v] = 0;
  BoundarySurface surface;
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v)
    if (surface_index[v] != kNotOnSurface) {
      surface_index[v] = surface.mesh_vertices.size();
      surface.mesh_vertices.push_back(v);
    }
  surface.triangles.reserve(boundary.size());
  for (const auto& triangle : boundary)
    surface.triangles.push_back({surface_index[triangle.vertices[0]], surface_index[triangle.vertices[1]], surface_index[triangle.vertices[2]]});
  return surface;
}

std::optional<SelfContact> first_self_contact_strain(const BoundarySurface& surface, const std::vector<std::array<double, 3>>& positions,
                                                     const std::vector<std::array<double, 3>>& displacement_per_unit_strain,
                                                     double strain_max) {
  check_input(surface, positions, displacement_per_unit_strain, strain_max);
  const Motion motion{positions, displacement_per_unit_strain};
  const auto& triangles = surface.triangles;
  const std::vector<Edge> edges = surface_edges(triangles);
  Contact best;

  std::vector<Box> triangle_boxes(triangles.size());
  for (std::size_t t = 0; t < triangles.size(); ++t) triangle_boxes[t] = swept_box(motion, triangles[t].data(), 3, strain_max);
  const BoxGrid triangle_grid(std::move(triangle_boxes));
  earliest_over(positions.size(), best, [&](std::size_t vertex, Contact& thread_best) {
    triangle_grid.visit_overlapping(swept_box(motion, &vertex, 1, strain_max), [&](std::size_t t) {
      Contact contact;
      if (!has_vertex(triangles[t], vertex) && vertex_triangle_contact(motion, vertex, t, triangles[t], strain_max, contact) &&
          earlier(contact, thread_best))
        thread_best = contact;
    });
  });

  std::vector<Box> edge_boxes(edges.size());
  for (std::size_t e = 0; e < edges.size(); ++e) edge_boxes[e] = swept_box(motion, edges[e].vertices.data(), 2, strain_max);
  const BoxGrid edge_grid(std::move(edge_boxes));
  earliest_over(edges.size(), best, [&](std::size_t first, Contact& thread_best) {
    edge_grid.visit_overlapping(edge_grid.box(first), [&](std::size_t second) {
      const auto& a = edges[first].vertices;
      const auto& b = edges[second].vertices;
      Contact contact;
      if (second > first && a[0] != b[0] && a[0] != b[1] && a[1] != b[0] && a[1] != b[1] &&
          edge_edge_contact(motion, first, edges[first], second, edges[second], strain_max, contact) &&
          earlier(contact, thread_best))
        thread_best = contact;
    });
  });

  if (!std::isfinite(best.strain)) return std::nullopt;
  SelfContact result;
  result.strain = best.strain;
  result.kind = best.kind;
  result.reference_points = best.reference_points;
  result.deformed_point = best.deformed_point;
  if (best.kind == SelfContact::Kind::kEdgeEdge) {
    result.triangles = {edges[best.first].triangle, edges[best.second].triangle};
  } else {
    // The vertex's side: its lowest-numbered triangle that shares no vertex with the one it hits
    // (there is one unless the two are within one ring of each other).
    const auto& hit = triangles[best.second];
    std::size_t own = triangles.size();
    for (std::size_t t = 0; t < triangles.size() && own == triangles.size(); ++t)
      if (has_vertex(triangles[t], best.first) &&
          std::none_of(hit.begin(), hit.end(), [&](std::size_t v) { return has_vertex(triangles[t], v); }))
        own = t;
    for (std::size_t t = 0; t < triangles.size() && own == triangles.size(); ++t)
      if (has_vertex(triangles[t], best.first)) own = t;
    result.triangles = {own, best.second};
  }
  return result;
}

}  // namespace demfem::meshing
