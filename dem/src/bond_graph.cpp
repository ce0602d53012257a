#include "demfem/dem/bond_graph.hpp"

#include <algorithm>
#include <functional>
#include <limits>
#include <numeric>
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

BondClusters intact_bond_clusters(const DemSystem& system) {
  const std::size_t n = system.particles().size();
  // Union-find with path halving; the root of every set is its lowest sphere, so the numbering below does not
  // depend on the order of the bonds.
  std::vector<std::int32_t> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  const auto root = [&parent](std::int32_t k) {
    while (parent[k] != k) k = parent[k] = parent[parent[k]];
    return k;
  };
  for (const Bond& b : system.bonds()) {
    if (b.state != BondState::kIntact) continue;
    const std::int32_t a = root(b.pair.i), c = root(b.pair.j);
    if (a != c) parent[std::max(a, c)] = std::min(a, c);
  }
  std::vector<std::int64_t> size_of_root(n, 0);
  for (std::size_t k = 0; k < n; ++k) ++size_of_root[root(static_cast<std::int32_t>(k))];
  std::vector<std::int32_t> roots;
  for (std::size_t k = 0; k < n; ++k)
    if (size_of_root[k] > 0) roots.push_back(static_cast<std::int32_t>(k));
  std::stable_sort(roots.begin(), roots.end(),
                   [&](std::int32_t a, std::int32_t c) { return size_of_root[a] > size_of_root[c]; });
  std::vector<std::int32_t> number_of_root(n, -1);
  BondClusters clusters;
  for (std::size_t c = 0; c < roots.size(); ++c) {
    number_of_root[roots[c]] = static_cast<std::int32_t>(c);
    clusters.sizes.push_back(size_of_root[roots[c]]);
  }
  clusters.cluster.resize(n);
  for (std::size_t k = 0; k < n; ++k) clusters.cluster[k] = number_of_root[root(static_cast<std::int32_t>(k))];
  return clusters;
}

std::int64_t BondClusters::count_with_share(double share) const {
  std::int64_t fragments = 0;
  while (fragments < static_cast<std::int64_t>(sizes.size()) && is_fragment(static_cast<std::int32_t>(fragments), share))
    ++fragments;  // sizes descend
  return fragments;
}

}  // namespace demfem::dem
