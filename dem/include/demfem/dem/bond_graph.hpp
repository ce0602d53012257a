#pragma once
// The initial bond graph of a DEM system and the shortest path through it between two spheres, used to
// tell a contact that closes a pore from one between neighbours of the same solid (issue 5 item 3).
#include <cstdint>
#include <vector>

#include "demfem/dem/system.hpp"

namespace demfem::dem {

class BondGraph {
 public:
  BondGraph() = default;
  /// Every bond of the system as an edge weighted by its current centre distance; built before the first
  /// step, so the weights are the centre distances at bonding.
  explicit BondGraph(const DemSystem& system);

  /// Length of the shortest bond path from sphere pair.i to the image of pair.j that the key names, when it
  /// is at most `limit`; infinity when it is longer or the two are not connected. A Dijkstra search that
  /// stops once every open path exceeds the limit, so it only visits the spheres within `limit` of pair.i.
  double shortest_path(const PairKey& pair, double limit) const;

 private:
  struct Edge {
    std::int32_t to = 0;
    std::int16_t shift_x = 0, shift_y = 0;  ///< periodic image of `to` seen from the edge's origin
    double length = 0;
  };
  std::vector<std::int32_t> offsets_;  ///< sphere k's edges are edges_[offsets_[k] .. offsets_[k + 1])
  std::vector<Edge> edges_;
};

/// The solid's pieces as the bonds hold them now (paper §4.4's fragments): the clusters of spheres joined by
/// intact bonds, numbered by size, the largest first (equal sizes: the one holding the lower engine sphere first).
struct BondClusters {
  std::vector<std::int32_t> cluster;  ///< per engine sphere: its cluster's number
  std::vector<std::int64_t> sizes;    ///< spheres per cluster, in cluster order (descending)
  /// Cluster c holds at least `share` of all spheres: a fragment, as opposed to debris.
  bool is_fragment(std::int32_t c, double share) const {
    return static_cast<double>(sizes[c]) >= share * static_cast<double>(cluster.size());
  }
  /// The clusters that are fragments.
  std::int64_t count_with_share(double share) const;
};
BondClusters intact_bond_clusters(const DemSystem& system);

}  // namespace demfem::dem
