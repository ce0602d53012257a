// The neighbour lists of DemSystem: spheres in spatial order, the cell search for pairs within range plus the
// skin, and the rebuild that turns pairs into new contacts and drops separated ones.
#include "demfem/dem/system.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>

#include "demfem/common/error.hpp"

namespace demfem::dem {

std::vector<std::int32_t> spatial_order(const std::vector<Sphere>& spheres) {
  std::vector<std::int32_t> order(spheres.size());
  for (std::size_t k = 0; k < spheres.size(); ++k) order[k] = static_cast<std::int32_t>(k);
  const auto valid = [](const Sphere& s) {
    return std::isfinite(s.x) && std::isfinite(s.y) && std::isfinite(s.z) && std::isfinite(s.r) && s.r > 0;
  };
  if (spheres.empty() || !std::all_of(spheres.begin(), spheres.end(), valid)) return order;
  Vec3 lower{spheres[0].x, spheres[0].y, spheres[0].z};
  double largest = 0;
  for (const Sphere& s : spheres) {
    lower = {std::min(lower.x, s.x), std::min(lower.y, s.y), std::min(lower.z, s.z)};
    largest = std::max(largest, s.r);
  }
  const double cell = 2.0 * largest;
  const auto c = [&](double x, double low) { return static_cast<std::int64_t>(std::floor((x - low) / cell)); };
  std::vector<std::tuple<std::int64_t, std::int64_t, std::int64_t, std::int32_t>> keys;
  keys.reserve(spheres.size());
  for (std::size_t k = 0; k < spheres.size(); ++k) {
    const Sphere& s = spheres[k];
    keys.emplace_back(c(s.z, lower.z), c(s.y, lower.y), c(s.x, lower.x), static_cast<std::int32_t>(k));
  }
  std::sort(keys.begin(), keys.end());
  for (std::size_t k = 0; k < keys.size(); ++k) order[k] = std::get<3>(keys[k]);
  return order;
}
// Cell list: cells at least one interaction range wide, so every pair within range lies in the 27
// cells around a sphere; periodic axes wrap with an image shift (the pair key stores it relative to
// the unwrapped positions, so it stays valid while spheres cross the boundary).
void DemSystem::collect_pairs(double extra_range, std::vector<PairKey>& out) {
  const Particles& p = particles_;
  const std::size_t n = p.size();
  const double max_radius = *std::max_element(p.radius.begin(), p.radius.end());
  const double range = 2.0 * max_radius + extra_range;

  wrapped_ = p.position;
  image_x_.assign(n, 0);
  image_y_.assign(n, 0);
  for (int a = 0; a < 2; ++a) {
    if (!periodicity_.periodic[a]) continue;
    std::vector<std::int32_t>& image = a == 0 ? image_x_ : image_y_;
    for (std::size_t k = 0; k < n; ++k) {
      const double shift = std::floor((wrapped_[k][a] - periodicity_.lower[a]) / periodicity_.length[a]);
      image[k] = static_cast<std::int32_t>(shift);
      wrapped_[k][a] -= shift * periodicity_.length[a];
    }
  }
  std::int64_t cells[3];
  double lower[3], width[3];
  for (int a = 0; a < 3; ++a) {
    if (a < 2 && periodicity_.periodic[a]) {
      cells[a] = static_cast<std::int64_t>(std::floor(periodicity_.length[a] / range));
      if (cells[a] < 3)
        throw InputError(fmt::format("periodic length {} along {} is shorter than three interaction ranges ({})",
                                     periodicity_.length[a], a == 0 ? 'x' : 'y', 3 * range));
      lower[a] = periodicity_.lower[a];
      width[a] = periodicity_.length[a] / static_cast<double>(cells[a]);
    } else {
      double lo = wrapped_[0][a], hi = lo;
      for (const Vec3& x : wrapped_) lo = std::min(lo, x[a]), hi = std::max(hi, x[a]);
      cells[a] = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::floor((hi - lo) / range)));
      lower[a] = lo;
      width[a] = cells[a] > 1 ? (hi - lo) / static_cast<double>(cells[a]) : std::max(range, hi - lo + range);
    }
  }
  // Sparse scenes: coarsen non-periodic axes so the grid has at most ~2 cells per sphere.
  const auto total_cells = [&] { return cells[0] * cells[1] * cells[2]; };
  while (total_cells() > 2 * static_cast<std::int64_t>(n) + 64) {
    int widest = -1;
    for (int a = 0; a < 3; ++a)
      if (!(a < 2 && periodicity_.periodic[a]) && cells[a] > 1 && (widest < 0 || cells[a] > cells[widest])) widest = a;
    if (widest < 0) break;
    const double extent = width[widest] * static_cast<double>(cells[widest]);
    cells[widest] = (cells[widest] + 1) / 2;
    width[widest] = extent / static_cast<double>(cells[widest]);
  }
  const auto cell_coordinate = [&](double x, int a) {
    const auto c = static_cast<std::int64_t>(std::floor((x - lower[a]) / width[a]));
    return std::clamp<std::int64_t>(c, 0, cells[a] - 1);
  };
  const std::int64_t ncells = total_cells();
  cell_of_.resize(n);
  cell_start_.assign(static_cast<std::size_t>(ncells) + 1, 0);
  for (std::size_t k = 0; k < n; ++k) {
    const std::int64_t c =
        cell_coordinate(wrapped_[k].x, 0) +
        cells[0] * (cell_coordinate(wrapped_[k].y, 1) + cells[1] * cell_coordinate(wrapped_[k].z, 2));
    cell_of_[k] = static_cast<std::int32_t>(c);
    ++cell_start_[static_cast<std::size_t>(c) + 1];
  }
  for (std::int64_t c = 0; c < ncells; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_particles_.resize(n);
  fill_.assign(cell_start_.begin(), cell_start_.end() - 1);
  for (std::size_t k = 0; k < n; ++k) cell_particles_[fill_[cell_of_[k]]++] = static_cast<std::int32_t>(k);

  out.clear();
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t first = out.size();
    const std::int64_t c = cell_of_[i];
    const std::int64_t home[3] = {c % cells[0], (c / cells[0]) % cells[1], c / (cells[0] * cells[1])};
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int offset[3] = {dx, dy, dz};
          std::int64_t neighbour[3];
          int shift[2] = {0, 0};
          bool inside = true;
          for (int a = 0; a < 3; ++a) {
            std::int64_t q = home[a] + offset[a];
            if (a < 2 && periodicity_.periodic[a]) {
              if (q < 0) q += cells[a], shift[a] = -1;
              if (q >= cells[a]) q -= cells[a], shift[a] = 1;
            } else if (q < 0 || q >= cells[a]) {
              inside = false;
            }
            neighbour[a] = q;
          }
          if (!inside) continue;
          const std::int64_t nc = neighbour[0] + cells[0] * (neighbour[1] + cells[1] * neighbour[2]);
          for (std::int32_t s = cell_start_[nc]; s < cell_start_[nc + 1]; ++s) {
            const std::int32_t j = cell_particles_[s];
            if (static_cast<std::size_t>(j) <= i) continue;
            Vec3 d = wrapped_[j] - wrapped_[i];
            d.x += shift[0] * periodicity_.length[0];
            d.y += shift[1] * periodicity_.length[1];
            const double reach = p.radius[i] + p.radius[j] + extra_range;
            const double d2 = norm2(d);
            if (d2 >= reach * reach) continue;
            if (d2 == 0.0) throw InputError(fmt::format("spheres {} and {} have the same centre", i, j));
            PairKey key;
            key.i = static_cast<std::int32_t>(i);
            key.j = j;
            key.shift_x = static_cast<std::int16_t>(shift[0] - image_x_[j] + image_x_[i]);
            key.shift_y = static_cast<std::int16_t>(shift[1] - image_y_[j] + image_y_[i]);
            out.push_back(key);
          }
        }
    std::sort(out.begin() + static_cast<std::ptrdiff_t>(first), out.end());
  }
}

void DemSystem::rebuild_neighbours() {
  collect_pairs(max_range_ + skin_, candidates_);
  std::swap(previous_contacts_, contacts_);
  contacts_.clear();
  std::size_t b = 0, c = 0, x = 0;
  for (const PairKey& key : candidates_) {
    while (b < bonds_.size() && bonds_.pair[b] < key) ++b;
    if (b < bonds_.size() && bonds_.pair[b] == key) continue;  // bonded pairs live in bonds_
    while (x < excluded_pairs_.size() && excluded_pairs_[x] < key) ++x;
    if (x < excluded_pairs_.size() && excluded_pairs_[x] == key) continue;
    while (c < previous_contacts_.size() && previous_contacts_.pair[c] < key) ++c;
    if (c < previous_contacts_.size() && previous_contacts_.pair[c] == key) {
      contacts_.append(previous_contacts_, c);
    } else {
      contacts_.append(key);
    }
  }
  previous_wall_contacts_.swap(wall_contacts_);
  wall_contacts_.clear();
  std::size_t w_prev = 0, face = 0;
  for (std::size_t k = 0; k < particles_.size(); ++k)
    for (std::size_t w = 0; w < walls_.size(); ++w) {
      WallContact key;
      key.wall = static_cast<std::int32_t>(w);
      key.particle = static_cast<std::int32_t>(k);
      const auto before = [&](const WallContact& wc) {
        return wc.particle < key.particle || (wc.particle == key.particle && wc.wall < key.wall);
      };
      while (face < plate_faces_.size() && before(plate_faces_[face])) ++face;
      const bool plate_face = face < plate_faces_.size() && !before(plate_faces_[face]) &&
                              plate_faces_[face].particle == key.particle && plate_faces_[face].wall == key.wall;
      const double gap = dot(particles_.position[k] - walls_[w].point, walls_[w].normal) - particles_.radius[k];
      if (plate_face) {
        key = plate_faces_[face];  // always listed: it presses on the plate from its initial gap
      } else {
        if (gap >= max_range_ + skin_) continue;
        key.reference_gap = initialized_ ? max_range_ : std::min(max_range_, gap);
        key.area_radius = key.stiffness_length = particles_.radius[k];
      }
      while (w_prev < previous_wall_contacts_.size() && before(previous_wall_contacts_[w_prev])) ++w_prev;
      const bool carried = w_prev < previous_wall_contacts_.size() &&
                           previous_wall_contacts_[w_prev].wall == key.wall &&
                           previous_wall_contacts_[w_prev].particle == key.particle;
      wall_contacts_.push_back(carried ? previous_wall_contacts_[w_prev] : key);
    }
  ++revision_;
  build_interaction_index();
  // The loading's step (the holds' own is derived again at each hold, retime).
  if (initialized_ && linear_dashpots_) smallest_stable_dt_ = std::min(smallest_stable_dt_, stable_limit());
  reference_positions_ = particles_.position;
  reference_wall_points_.clear();
  for (const Wall& w : walls_) reference_wall_points_.push_back(w.point);
  ++rebuilds_;
}

}  // namespace demfem::dem
