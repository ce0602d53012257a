#pragma once
// Private to demfem_fem: which tet of a TetMesh contains a point (plain C++, no deal.II, so it
// compiles in seconds apart from the solver).
#include <array>
#include <cstddef>
#include <optional>
#include <vector>

#include "demfem/meshing/tet_mesh.hpp"

namespace demfem::fem::internal {

struct LocatedPoint {
  std::size_t tet;
  std::array<double, 4> barycentric;
};

/// Point location on a uniform grid of buckets over the mesh box, each listing (in mesh order)
/// the tets whose bounding box overlaps it: O(1) per point after an O(tets) build, where a scan
/// of every tet per point took tens of seconds for the ~10^4 section points of a validation run.
class TetLocator {
 public:
  explicit TetLocator(const meshing::TetMesh& mesh);
  /// The first tet (in mesh order) that contains p, with a relative tolerance for points on faces.
  std::optional<LocatedPoint> locate(const std::array<double, 3>& p) const;
  /// The point of the mesh nearest to p (on a boundary triangle when p lies outside), located in the tet it
  /// lies in; the nearest vertex where that point's tet cannot be told (a boundary triangle no tet owns).
  LocatedPoint nearest_point(const std::array<double, 3>& p, std::array<double, 3>& nearest) const;

 private:
  std::array<double, 3> nearest_vertex(const std::array<double, 3>& p) const;
  std::array<std::size_t, 3> bucket_of(const std::array<double, 3>& p) const;
  std::size_t flat(const std::array<std::size_t, 3>& b) const { return (b[2] * dims_[1] + b[1]) * dims_[0] + b[0]; }

  const meshing::TetMesh& mesh_;
  std::array<double, 3> lo_{}, inverse_size_{};
  std::array<std::size_t, 3> dims_{1, 1, 1};
  std::vector<std::size_t> offset_, tets_;  // CSR: bucket -> tets
};

}  // namespace demfem::fem::internal
