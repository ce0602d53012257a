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

}  // namespace demfem::dem
