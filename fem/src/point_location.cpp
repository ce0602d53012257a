#include "point_location.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "demfem/common/error.hpp"

namespace demfem::fem::internal {
namespace {

using Vec3 = std::array<double, 3>;

// Bounding box of tet t, widened by the same relative slack the containment test allows.
void tet_box(const meshing::TetMesh& mesh, std::size_t t, Vec3& lo, Vec3& hi) {
  lo = hi = mesh.vertices[mesh.tets[t][0]];
  for (std::size_t v : mesh.tets[t])
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], mesh.vertices[v][a]);
      hi[a] = std::max(hi[a], mesh.vertices[v][a]);
    }
  for (int a = 0; a < 3; ++a) {
    const double slack = 1e-9 * (hi[a] - lo[a]);
    lo[a] -= slack;
    hi[a] += slack;
  }
}

double det3(const double m[3][3]) {
  return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
         m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
}

// Barycentric coordinates of p with respect to tet t, by Cramer's rule.
std::array<double, 4> barycentric(const meshing::TetMesh& mesh, std::size_t t, const Vec3& p) {
  const auto& c = mesh.tets[t];
  const Vec3& x0 = mesh.vertices[c[0]];
  double m[3][3];
  for (int col = 0; col < 3; ++col)
    for (int row = 0; row < 3; ++row) m[row][col] = mesh.vertices[c[static_cast<std::size_t>(col) + 1]][row] - x0[row];
  const double r[3] = {p[0] - x0[0], p[1] - x0[1], p[2] - x0[2]};
  const double det = det3(m);
  std::array<double, 4> l{};
  for (int k = 0; k < 3; ++k) {
    double a[3][3];
    for (int row = 0; row < 3; ++row)
      for (int col = 0; col < 3; ++col) a[row][col] = col == k ? r[row] : m[row][col];
    l[static_cast<std::size_t>(k) + 1] = det3(a) / det;
  }
  l[0] = 1 - l[1] - l[2] - l[3];
  return l;
}

// Barycentric coordinates of p in tet t when p lies in it (each >= -1e-10).
std::optional<std::array<double, 4>> barycentric_if_inside(const meshing::TetMesh& mesh, std::size_t t, const Vec3& p) {
  Vec3 lo, hi;
  tet_box(mesh, t, lo, hi);
  for (int a = 0; a < 3; ++a)
    if (p[a] < lo[a] || p[a] > hi[a]) return std::nullopt;
  const std::array<double, 4> l = barycentric(mesh, t, p);
  constexpr double kTolerance = -1e-10;
  if (std::all_of(l.begin(), l.end(), [](double x) { return x >= kTolerance; })) return l;
  return std::nullopt;
}

Vec3 minus(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// The point of triangle (a, b, c) nearest to p: the Voronoi regions of its vertices, edges and face in turn
// (Ericson, Real-Time Collision Detection, 5.1.5).
Vec3 nearest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const auto along = [](const Vec3& from, const Vec3& edge, double t) {
    return Vec3{from[0] + t * edge[0], from[1] + t * edge[1], from[2] + t * edge[2]};
  };
  const Vec3 ab = minus(b, a), ac = minus(c, a), ap = minus(p, a);
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vec3 bp = minus(p, b);
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return along(a, ab, d1 / (d1 - d3));
  const Vec3 cp = minus(p, c);
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return along(a, ac, d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) return along(b, minus(c, b), (d4 - d3) / ((d4 - d3) + (d5 - d6)));
  const double denominator = 1 / (va + vb + vc);
  const double v = vb * denominator, w = vc * denominator;
  return {a[0] + ab[0] * v + ac[0] * w, a[1] + ab[1] * v + ac[1] * w, a[2] + ab[2] * v + ac[2] * w};
}

// Barycentric coordinates of p in tet t, clamped to the tet and renormalised (p on its face, up to rounding).
std::array<double, 4> clamped_barycentric(const meshing::TetMesh& mesh, std::size_t t, const Vec3& p) {
  std::array<double, 4> l = barycentric(mesh, t, p);
  double sum = 0;
  for (double& x : l) sum += (x = std::max(x, 0.0));
  for (double& x : l) x /= sum;
  return l;
}

}  // namespace

TetLocator::TetLocator(const meshing::TetMesh& mesh) : mesh_(mesh) {
  const meshing::Box box = meshing::bounding_box(mesh.vertices);
  lo_ = box.lo;
  // About one bucket per 8 tets: a bucket then lists a few tens of tets, and a tet overlaps a few
  // buckets (the lists hold ~3 entries per tet).
  double volume = 1;
  for (int a = 0; a < 3; ++a) volume *= std::max(box.extent(a), 1e-300);
  const double size = std::cbrt(8 * volume / static_cast<double>(std::max<std::size_t>(mesh.tets.size(), 1)));
  for (int a = 0; a < 3; ++a) {
    dims_[a] = std::clamp<std::size_t>(static_cast<std::size_t>(box.extent(a) / size), 1, 1024);
    inverse_size_[a] = box.extent(a) > 0 ? static_cast<double>(dims_[a]) / box.extent(a) : 0;
  }
  offset_.assign(dims_[0] * dims_[1] * dims_[2] + 1, 0);
  // Two passes (count, then fill in tet order), so every bucket lists its tets in mesh order.
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<std::size_t> next;
    if (pass == 1) {
      std::partial_sum(offset_.begin(), offset_.end(), offset_.begin());
      tets_.resize(offset_.back());
      next.assign(offset_.begin(), offset_.end() - 1);
    }
    for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
      Vec3 lo, hi;
      tet_box(mesh, t, lo, hi);
      const auto first = bucket_of(lo), last = bucket_of(hi);
      for (std::size_t k = first[2]; k <= last[2]; ++k)
        for (std::size_t j = first[1]; j <= last[1]; ++j)
          for (std::size_t i = first[0]; i <= last[0]; ++i) {
            const std::size_t b = flat({i, j, k});
            if (pass == 0) ++offset_[b + 1];
            else tets_[next[b]++] = t;
          }
    }
  }
}

std::array<std::size_t, 3> TetLocator::bucket_of(const Vec3& p) const {
  std::array<std::size_t, 3> b{};
  for (int a = 0; a < 3; ++a) {
    const double x = std::floor((p[a] - lo_[a]) * inverse_size_[a]);
    b[a] = x <= 0 ? 0 : std::min(static_cast<std::size_t>(x), dims_[a] - 1);
  }
  return b;
}

std::optional<LocatedPoint> TetLocator::locate(const Vec3& p) const {
  const std::size_t b = flat(bucket_of(p));
  for (std::size_t i = offset_[b]; i < offset_[b + 1]; ++i)
    if (const auto l = barycentric_if_inside(mesh_, tets_[i], p)) return LocatedPoint{tets_[i], *l};
  return std::nullopt;
}

Vec3 TetLocator::nearest_vertex(const Vec3& p) const {
  double best = std::numeric_limits<double>::infinity();
  Vec3 nearest = p;
  for (const auto& v : mesh_.vertices) {
    const double d2 = std::pow(v[0] - p[0], 2) + std::pow(v[1] - p[1], 2) + std::pow(v[2] - p[2], 2);
    if (d2 < best) {
      best = d2;
      nearest = v;
    }
  }
  return nearest;
}

LocatedPoint TetLocator::nearest_point(const Vec3& p, Vec3& nearest) const {
  // The nearest point of a solid's mesh to a point outside it lies on its boundary: every boundary triangle,
  // once per outside point (a few per run, and the section points near the surface).
  double best = std::numeric_limits<double>::infinity();
  std::size_t best_triangle = mesh_.boundary.size();
  for (std::size_t t = 0; t < mesh_.boundary.size(); ++t) {
    const auto& v = mesh_.boundary[t].vertices;
    const Vec3 q = nearest_on_triangle(p, mesh_.vertices[v[0]], mesh_.vertices[v[1]], mesh_.vertices[v[2]]);
    const Vec3 d = minus(q, p);
    if (dot(d, d) < best) {
      best = dot(d, d);
      best_triangle = t;
      nearest = q;
    }
  }
  if (best_triangle < mesh_.boundary.size()) {
    // The tet the triangle bounds: the one holding its three vertices.
    const auto& triangle = mesh_.boundary[best_triangle].vertices;
    for (std::size_t t = 0; t < mesh_.tets.size(); ++t) {
      const auto& tet = mesh_.tets[t];
      const auto holds = [&](std::size_t v) { return std::find(tet.begin(), tet.end(), v) != tet.end(); };
      if (holds(triangle[0]) && holds(triangle[1]) && holds(triangle[2])) return {t, clamped_barycentric(mesh_, t, nearest)};
    }
  }
  nearest = nearest_vertex(p);
  if (const auto found = locate(nearest)) return *found;
  throw RunError("fem: a mesh vertex could not be located in its own mesh");
}

}  // namespace demfem::fem::internal
