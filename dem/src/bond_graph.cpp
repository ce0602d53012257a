#include "demfem/dem/bond_graph.hpp"

#include <functional>
#include <limits>
#include <queue>
#include <unordered_map>
#include <utility>

namespace demfem::dem {
namespace {

/// A sphere together with the periodic image it is reached in: a path that winds around a periodic box
/// ends at another image of the target, which is not the contact's pair.
std::uint64_t image_key(std::int32_t sphere, int shift_x, int shift_y) {
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(sphere)) << 32) |
         (static_cast<std::uint64_t>(static_cast<std::uint16_t>(shift_x)) << 16) |
         static_cast<std::uint64_t>(static_cast<std::uint16_t>(shift_y));
}

}  // namespace

BondGraph::BondGraph(const DemSystem& system) {
  const std::vector<Bond>& bonds = system.bonds();
  offsets_.assign(system.particles().size() + 1, 0);
  for (const Bond& b : bonds) ++offsets_[b.pair.i + 1], ++offsets_[b.pair.j + 1];
  for (std::size_t k = 1; k < offsets_.size(); ++k) offsets_[k] += offsets_[k - 1];
  edges_.resize(2 * bonds.size());
  std::vector<std::int32_t> fill(offsets_.begin(), offsets_.end() - 1);
  for (const Bond& b : bonds) {
    const double length = norm(system.branch(b.pair));
    const auto sx = b.pair.shift_x, sy = b.pair.shift_y;
    edges_[fill[b.pair.i]++] = {b.pair.j, sx, sy, length};
    edges_[fill[b.pair.j]++] = {b.pair.i, static_cast<std::int16_t>(-sx), static_cast<std::int16_t>(-sy), length};
  }
}

double BondGraph::shortest_path(const PairKey& pair, double limit) const {
  struct Open {
    double distance;
    std::int32_t sphere;
    int shift_x, shift_y;
    bool operator>(const Open& o) const { return distance > o.distance; }
  };
  std::priority_queue<Open, std::vector<Open>, std::greater<>> open;
  std::unordered_map<std::uint64_t, double> best_distance;
  open.push({0.0, pair.i, 0, 0});
  best_distance[image_key(pair.i, 0, 0)] = 0.0;
  while (!open.empty()) {
    const Open here = open.top();
    open.pop();
    // An entry queued before a shorter path to its sphere was found.
    if (here.distance > best_distance.at(image_key(here.sphere, here.shift_x, here.shift_y))) continue;
    if (here.sphere == pair.j && here.shift_x == pair.shift_x && here.shift_y == pair.shift_y) return here.distance;
    for (std::int32_t e = offsets_[here.sphere]; e < offsets_[here.sphere + 1]; ++e) {
      const Edge& edge = edges_[e];
      const double distance = here.distance + edge.length;
      if (distance > limit) continue;
      const int sx = here.shift_x + edge.shift_x, sy = here.shift_y + edge.shift_y;
      const auto [it, inserted] = best_distance.try_emplace(image_key(edge.to, sx, sy), distance);
      if (!inserted && it->second <= distance) continue;
      it->second = distance;
      open.push({distance, edge.to, sx, sy});
    }
  }
  return std::numeric_limits<double>::infinity();
}

}  // namespace demfem::dem
