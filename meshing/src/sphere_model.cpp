#include "demfem/meshing/sphere_model.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>

#include <fmt/format.h>

#include "demfem/common/error.hpp"

namespace demfem::meshing {

void SphereModelParams::validate() const {
  require_non_negative("eps", eps);
  if (r_max) {
    require_finite("r_max", *r_max);
    if (*r_max < 0.5) throw InputError(fmt::format("r_max = {} is below the smallest sphere radius 0.5", *r_max));
  }
  if (r_min) require_finite("r_min", *r_min);
}

std::vector<std::uint16_t> initial_radii(const VoxelImage& image, const SphereModelParams& params) {
  params.validate();
  if (image.size() >= (std::size_t(1) << 32)) throw InputError("image has more than 2^32 voxels");
  const std::vector<std::uint32_t> d2 = squared_distance_map(image, params.outside);
  // R_max cut (DESIGN.md §3.3): the largest k + 0.5 <= r_max, i.e. half_steps <= floor(r_max - 0.5).
  const std::uint32_t cap =
      params.r_max ? static_cast<std::uint32_t>(std::min(std::floor(*params.r_max - 0.5), 65534.0)) : 65534;
  std::vector<std::uint16_t> radii(image.size(), kNotSolid);
  bool unbounded = false;
  for (std::size_t v = 0; v < image.size(); ++v) {
    if (!image.data[v]) continue;
    std::uint32_t half_steps;
    if (d2[v] == kNoVoid) {
      unbounded = true;
      half_steps = cap;
    } else {
      // r = floor(EDT) - 0.5 (DESIGN.md §3.2); a solid voxel has EDT >= 1, so half_steps >= 0.
      half_steps = std::min(integer_sqrt(d2[v]) - 1, cap);
    }
    radii[v] = static_cast<std::uint16_t>(half_steps);
  }
  if (unbounded && !params.r_max)
    throw InputError("the solid touches no void (outside counted as solid), so sphere radii are unbounded: set r_max");
  return radii;
}

std::vector<VoxelSphere> reduce_spheres(const VoxelImage& image, const std::vector<std::uint16_t>& radii, double eps) {
  const std::int64_t nx = image.nx(), ny = image.ny(), nz = image.nz();
  // Bucket the candidates by radius; within a bucket the linear index increases, which is the
  // tie rule. Selection order = buckets from the largest radius down.
  std::uint16_t max_steps = 0;
  std::size_t n_solid = 0;
  for (std::uint16_t r : radii)
    if (r != kNotSolid) {
      max_steps = std::max(max_steps, r);
      ++n_solid;
    }
  std::vector<std::size_t> bucket_start(std::size_t(max_steps) + 2, 0);
  for (std::uint16_t r : radii)
    if (r != kNotSolid) ++bucket_start[max_steps - r + 1];
  for (std::size_t b = 1; b < bucket_start.size(); ++b) bucket_start[b] += bucket_start[b - 1];
  std::vector<std::uint32_t> order(n_solid);
  {
    std::vector<std::size_t> fill(bucket_start.begin(), bucket_start.end() - 1);
    for (std::size_t v = 0; v < radii.size(); ++v)
      if (radii[v] != kNotSolid) order[fill[max_steps - radii[v]]++] = static_cast<std::uint32_t>(v);
  }

  // alive[v]: voxel v is a sphere still in {R} (not yet kept, not removed).
  std::vector<std::uint8_t> alive(radii.size(), 0);
  for (std::size_t v = 0; v < radii.size(); ++v) alive[v] = radii[v] != kNotSolid;

  std::vector<VoxelSphere> kept;
  for (std::uint32_t a : order) {
    if (!alive[a]) continue;
    alive[a] = 0;
    kept.push_back({a, radii[a]});
    const double r_a = radii[a] + 0.5;
    // Every remaining B has R_B <= R_A, so R_A - R_B + ε R_B <= max(R_A, ε R_A): the search cube.
    // No partner lies farther than the image's diagonal, so the reach is cut there (a huge eps would overflow the
    // integer half-width otherwise).
    const double reach_max = std::min(std::max(r_a, eps * r_a), double(nx + ny + nz));
    const auto half = static_cast<std::int64_t>(std::floor(reach_max));
    const std::int64_t ai = a % nx, aj = (a / nx) % ny, ak = a / (nx * ny);
    for (std::int64_t k = std::max<std::int64_t>(0, ak - half); k <= std::min(nz - 1, ak + half); ++k) {
      const std::int64_t dk2 = (k - ak) * (k - ak);
      for (std::int64_t j = std::max<std::int64_t>(0, aj - half); j <= std::min(ny - 1, aj + half); ++j) {
        const std::int64_t djk2 = dk2 + (j - aj) * (j - aj);
        const double rest = reach_max * reach_max - double(djk2);
        if (rest < 0) continue;
        const auto span = static_cast<std::int64_t>(std::floor(std::sqrt(rest)));
        const std::size_t row = static_cast<std::size_t>(nx * (j + ny * k));
        for (std::int64_t i = std::max<std::int64_t>(0, ai - span); i <= std::min(nx - 1, ai + span); ++i) {
          const std::size_t b = row + static_cast<std::size_t>(i);
          if (!alive[b]) continue;
          if (removes(r_a, radii[b] + 0.5, eps, double(djk2 + (i - ai) * (i - ai)))) alive[b] = 0;
        }
      }
    }
  }
  return kept;
}

SphereModel build_sphere_model(const VoxelImage& image, const SphereModelParams& params) {
  const std::vector<std::uint16_t> radii = initial_radii(image, params);
  SphereModel model;
  model.n_initial = image.count_solid();
  if (model.n_initial == 0) throw InputError("image has no solid voxels");
  std::vector<VoxelSphere> kept = reduce_spheres(image, radii, params.eps);
  model.n_before_rmin = kept.size();
  if (params.r_min) {
    kept = drop_below(kept, *params.r_min);
    if (kept.empty()) throw InputError(fmt::format("r_min = {} removes every sphere", *params.r_min));
  }
  model.radius_histogram = radius_histogram(kept);
  model.kept = std::move(kept);
  return model;
}

std::vector<VoxelSphere> drop_below(const std::vector<VoxelSphere>& kept, double r_min) {
  std::vector<VoxelSphere> out;
  std::copy_if(kept.begin(), kept.end(), std::back_inserter(out), [&](const VoxelSphere& s) { return s.radius() >= r_min; });
  return out;
}

std::vector<std::size_t> radius_histogram(const std::vector<VoxelSphere>& spheres) {
  std::vector<std::size_t> histogram;
  for (const VoxelSphere& s : spheres) {
    if (histogram.size() <= s.half_steps) histogram.resize(std::size_t(s.half_steps) + 1, 0);
    ++histogram[s.half_steps];
  }
  return histogram;
}

std::vector<Sphere> to_spheres(const VoxelImage& image, const std::vector<VoxelSphere>& kept) {
  std::vector<Sphere> spheres;
  spheres.reserve(kept.size());
  const std::int64_t nx = image.nx(), ny = image.ny();
  for (const VoxelSphere& s : kept) {
    const std::int64_t v = s.voxel;
    spheres.push_back({double(v % nx) + 0.5, double((v / nx) % ny) + 0.5, double(v / (nx * ny)) + 0.5, s.radius()});
  }
  return spheres;
}

AutoSphereChoice choose_sphere_model(const VoxelImage& solid, double spheres_per_solid_voxel, OutsideIs outside) {
  require_positive("spheres per solid voxel", spheres_per_solid_voxel);
  AutoSphereChoice choice;
  choice.budget = static_cast<std::size_t>(std::max(1.0, spheres_per_solid_voxel * static_cast<double>(solid.count_solid())));
  SphereModelParams p;
  p.eps = 1.0;
  p.r_min = 1.0;
  p.outside = outside;
  // Finest first: the first model within the budget is the choice; none at all (0) is the coarsest. When none is
  // within it, the model with the fewest spheres.
  std::optional<std::size_t> fewest;
  for (const double r_max : {1.5, 2.5, 3.5, 4.5, 5.5, 6.5, 8.5, 10.5, 14.5, 0.0}) {
    if (r_max > 0) p.r_max = r_max; else p.r_max.reset();
    const std::size_t count = build_sphere_model(solid, p).kept.size();
    choice.candidates.emplace_back(r_max, count);
    if (count <= choice.budget) {
      choice.params = p;
      choice.spheres = count;
      return choice;
    }
    if (!fewest || count < *fewest) fewest = count, choice.params = p;
  }
  choice.within_budget = false;
  choice.spheres = *fewest;
  return choice;
}

}  // namespace demfem::meshing
