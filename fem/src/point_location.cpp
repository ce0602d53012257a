#include "point_location.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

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

// Barycentric coordinates of p in tet t when p lies in it (each >= -1e-10), by Cramer's rule.
std::optional<std::array<double, 4>> barycentric_if_inside(const meshing::TetMesh& mesh, std::size_t t, const Vec3& p) {
  Vec3 lo, hi;
  tet_box(mesh, t, lo, hi);
  for (int a = 0; a < 3; ++a)
    if (p[a] < lo[a] || p[a] > hi[a]) return std::nullopt;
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
  constexpr double kTolerance = -1e-10;
  if (std::all_of(l.begin(), l.end(), [](double x) { return x >= kTolerance; })) return l;
  return std::nullopt;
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

}  // namespace demfem::fem::internal
