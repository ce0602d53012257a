#include "demfem/properties/voxelize.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "demfem/common/case_table.hpp"
#include "demfem/common/error.hpp"
#include "demfem/common/vtk_reader.hpp"
#include "demfem/meshing/fidelity.hpp"

namespace demfem::properties {

SampleGrid sample_grid(const SphereFrame& rest) {
  if (rest.radii.empty()) throw InputError("voxelize: the strain-0 frame has no spheres");
  std::array<double, 3> low{}, high{};
  low.fill(INFINITY), high.fill(-INFINITY);
  for (std::size_t s = 0; s < rest.radii.size(); ++s)
    for (int a = 0; a < 3; ++a) {
      low[a] = std::min(low[a], rest.centres[3 * s + a] - rest.radii[s]);
      high[a] = std::max(high[a], rest.centres[3 * s + a] + rest.radii[s]);
    }
  // Rounded out to whole voxels, with a tolerance for the last bits of a sphere surface on a voxel face.
  constexpr double kSlack = 1e-6;
  SampleGrid grid;
  for (int a = 0; a < 3; ++a) {
    grid.lower[a] = std::int64_t(std::floor(low[a] + kSlack));
    grid.dims[a] = std::int64_t(std::ceil(high[a] - kSlack)) - grid.lower[a];
  }
  return grid;
}

std::int64_t compressed_layers(const SampleGrid& grid, double strain) {
  // Centre k + 1/2 below the plate at (1 - strain) nz (from the grid's bottom).
  const double plate = (1.0 - strain) * double(grid.dims[2]);
  return std::clamp<std::int64_t>(std::int64_t(std::ceil(plate - 0.5)), 0, grid.dims[2]);
}

VoxelRule parse_voxel_rule(const std::string& name, const std::string& where) {
  if (name == "half_volume") return VoxelRule::half_volume;
  if (name == "centre") return VoxelRule::centre;
  throw InputError(fmt::format("{} = \"{}\": the voxel rule is half_volume or centre", where, name));
}

std::string to_string(VoxelRule rule) { return rule == VoxelRule::centre ? "centre" : "half_volume"; }

std::string voxel_rule_text(VoxelRule rule) {
  return rule == VoxelRule::centre ? "a voxel is solid when its centre lies in a sphere of the frame (radius + sphere_growth)"
                                   : "a voxel is solid when more than half of its volume below the top plate lies in the spheres of "
                                     "the frame (radius + sphere_growth; 4^3 sub-samples per voxel)";
}

namespace {

constexpr int kSub = 4;  // sub-samples per voxel edge: the centres of a 4^3 sub-grid

/// Counts, voxel by voxel, the sub-samples below the plate that lie in a sphere (each counted once however many
/// spheres hold it), one voxel layer at a time; `layers` layers from the bottom, the last ones possibly cut by
/// the plate. Every voxel's count is the same for any thread count.
struct SubVoxelCover {
  std::vector<std::uint8_t> covered;  // per voxel, 0 .. 64
  std::vector<int> levels;            // per layer: its sub-sample levels below the plate, 0 .. 4
};

SubVoxelCover cover_sub_samples(const std::vector<Sphere>& spheres, const meshing::Dims& dims, std::int64_t layers, double plate) {
  const std::int64_t nx = dims[0], ny = dims[1], fx = kSub * nx, fy = kSub * ny;
  SubVoxelCover cover;
  cover.covered.assign(std::size_t(nx * ny * layers), 0);
  cover.levels.resize(std::size_t(layers));
  std::vector<std::vector<std::uint32_t>> in_layer(static_cast<std::size_t>(layers));
  for (std::uint32_t s = 0; s < spheres.size(); ++s) {
    const std::int64_t lo = std::max<std::int64_t>(0, std::int64_t(std::floor(spheres[s].z - spheres[s].r)));
    const std::int64_t hi = std::min<std::int64_t>(layers - 1, std::int64_t(std::floor(spheres[s].z + spheres[s].r)));
    for (std::int64_t k = lo; k <= hi; ++k) in_layer[std::size_t(k)].push_back(s);
  }
#pragma omp parallel
  {
    std::vector<std::uint8_t> fine(std::size_t(fx * fy * kSub));
#pragma omp for schedule(dynamic, 1)
    for (std::int64_t k = 0; k < layers; ++k) {
      int levels = 0;
      while (levels < kSub && double(k) + (levels + 0.5) / kSub < plate) ++levels;
      cover.levels[std::size_t(k)] = levels;
      std::fill(fine.begin(), fine.end(), 0);
      for (const std::uint32_t s : in_layer[std::size_t(k)]) {
        const Sphere& sp = spheres[s];
        for (int q = 0; q < levels; ++q) {
          const double dz = double(k) + (q + 0.5) / kSub - sp.z, rz2 = sp.r * sp.r - dz * dz;
          if (rz2 < 0) continue;
          const double ry = std::sqrt(rz2);
          // Sub-sample rows b with centre (b + 1/2) / kSub in [y - ry, y + ry], and in each the run along x.
          const std::int64_t b0 = std::max<std::int64_t>(0, std::int64_t(std::ceil((sp.y - ry) * kSub - 0.5)));
          const std::int64_t b1 = std::min<std::int64_t>(fy - 1, std::int64_t(std::floor((sp.y + ry) * kSub - 0.5)));
          for (std::int64_t b = b0; b <= b1; ++b) {
            const double dy = (double(b) + 0.5) / kSub - sp.y, rx2 = rz2 - dy * dy;
            if (rx2 < 0) continue;
            const double rx = std::sqrt(rx2);
            const std::int64_t a0 = std::max<std::int64_t>(0, std::int64_t(std::ceil((sp.x - rx) * kSub - 0.5)));
            const std::int64_t a1 = std::min<std::int64_t>(fx - 1, std::int64_t(std::floor((sp.x + rx) * kSub - 0.5)));
            if (a0 <= a1) std::fill_n(fine.begin() + (q * fy + b) * fx + a0, a1 - a0 + 1, std::uint8_t(1));
          }
        }
      }
      for (std::int64_t j = 0; j < ny; ++j)
        for (std::int64_t i = 0; i < nx; ++i) {
          int count = 0;
          for (int q = 0; q < levels; ++q)
            for (int b = 0; b < kSub; ++b)
              for (int a = 0; a < kSub; ++a) count += fine[std::size_t((q * fy + kSub * j + b) * fx + kSub * i + a)];
          cover.covered[std::size_t(i + nx * (j + ny * k))] = std::uint8_t(count);
        }
    }
  }
  return cover;
}

}  // namespace

void VoxelizeOptions::validate() const {
  if (!(growth >= 0 && growth <= 0.49)) throw InputError("properties.sphere_growth must lie in [0, 0.49] (voxels)");
  if (walls_at_spheres && rule != VoxelRule::centre)
    throw InputError("LBM walls at the spheres need the centre voxel rule, so that the image is the spheres' union "
                     "(properties.lbm_walls = \"spheres\" with voxel_rule = \"centre\"; demfem dem --lbm-walls spheres --voxel-rule centre)");
}

VoxelizeOptions read_voxelize_options(TableReader& table) {
  VoxelizeOptions options;
  options.rule = parse_voxel_rule(table.string("voxel_rule", to_string(options.rule)), table.name("voxel_rule"));
  options.growth = table.number("sphere_growth", options.growth);
  const std::string walls = table.string("lbm_walls", "halfway");
  if (walls != "halfway" && walls != "spheres")
    throw InputError(fmt::format("{} = \"{}\": the LBM's walls are halfway (between voxels, the paper's) or spheres (at the "
                                 "states' sphere surfaces)",
                                 table.name("lbm_walls"), walls));
  options.walls_at_spheres = walls == "spheres";
  options.validate();
  return options;
}

std::vector<Sphere> grid_spheres(const SphereFrame& frame, const SampleGrid& grid, double growth) {
  std::vector<Sphere> spheres(frame.radii.size());
  for (std::size_t s = 0; s < spheres.size(); ++s)
    spheres[s] = {frame.centres[3 * s] - double(grid.lower[0]), frame.centres[3 * s + 1] - double(grid.lower[1]),
                  frame.centres[3 * s + 2] - double(grid.lower[2]), frame.radii[s] + growth};
  return spheres;
}

VoxelizedState voxelize(const SphereFrame& frame, const SampleGrid& grid, double strain, const VoxelizeOptions& options) {
  const std::vector<Sphere> spheres = grid_spheres(frame, grid, options.growth);
  const std::int64_t kept = compressed_layers(grid, strain);
  const double plate = (1.0 - strain) * double(grid.dims[2]);
  // Every layer with sub-samples below the plate counts for the union; the image keeps those whose centres are.
  const std::int64_t touched = std::min<std::int64_t>(grid.dims[2], std::int64_t(std::ceil(plate - 0.5 / kSub)));
  const SubVoxelCover cover = cover_sub_samples(spheres, grid.dims, std::max(kept, touched), plate);
  VoxelizedState state;
  double in_box = 0, in_spheres = 0;
  for (std::size_t v = 0; v < cover.covered.size(); ++v) {
    in_box += kSub * kSub * cover.levels[v / std::size_t(grid.dims[0] * grid.dims[1])];
    in_spheres += cover.covered[v];
  }
  state.union_porosity = in_box > 0 ? 1.0 - in_spheres / in_box : 0.0;
  const meshing::Dims dims{grid.dims[0], grid.dims[1], kept};
  if (options.rule == VoxelRule::centre) {
    state.image = meshing::voxelize_spheres(spheres, dims);
    return state;
  }
  state.image = meshing::make_image(dims);
  const std::size_t layer = std::size_t(grid.dims[0] * grid.dims[1]);
  for (std::size_t v = 0; v < state.image.data.size(); ++v)
    state.image.data[v] = 2 * int(cover.covered[v]) > kSub * kSub * cover.levels[v / layer];
  return state;
}

SphereFrame read_sphere_frame(const std::string& path) {
  const vtk::PolyData poly = vtk::read_vtp_points(path);
  SphereFrame frame;
  frame.centres = poly.points;
  for (const vtk::Array& a : poly.point_data)
    if (a.name == "radius") frame.radii = a.values;
  if (frame.radii.size() * 3 != frame.centres.size()) throw InputError(fmt::format("{}: no sphere radius array", path));
  for (double v : frame.centres) require_finite(fmt::format("{}: a sphere coordinate", path), v);
  for (double r : frame.radii) require_positive(fmt::format("{}: a sphere radius", path), r);
  return frame;
}

std::vector<DemState> read_dem_states(const std::string& dem_dir, std::vector<double> strains) {
  const std::filesystem::path pvd = std::filesystem::path(dem_dir) / "dem.pvd";
  if (!std::filesystem::exists(pvd))
    throw InputError(fmt::format("{}: no DEM frames (dem.pvd): run `demfem dem ... --out {} --record-strains ...` first",
                                 dem_dir, dem_dir));
  const std::vector<std::pair<double, std::string>> frames = vtk::read_pvd(pvd.string());
  strains.push_back(0.0);
  for (double s : strains)
    if (!std::isfinite(s) || s < 0 || s >= 1) throw InputError(fmt::format("strain {} is not a strain in [0, 1)", s));
  std::sort(strains.begin(), strains.end());
  strains.erase(std::unique(strains.begin(), strains.end()), strains.end());
  std::vector<DemState> states;
  for (double strain : strains) {
    const auto frame = std::find_if(frames.begin(), frames.end(), [&](const auto& f) {
      return std::abs(f.first - strain) <= 1e-9 * std::max(1.0, std::abs(strain));
    });
    if (frame == frames.end()) {
      std::vector<std::string> have;
      for (const auto& f : frames) have.push_back(fmt::format("{:g}", f.first));
      throw InputError(fmt::format("{}: no frame at strain {:g} (frames at {}); record it with demfem dem --record-strains",
                                   dem_dir, strain, fmt::join(have, ", ")));
    }
    states.push_back({strain, read_sphere_frame((std::filesystem::path(dem_dir) / frame->second).string())});
  }
  return states;
}

std::string state_image_name(double strain) { return fmt::format("strain_{:.4f}.mhd", strain); }

}  // namespace demfem::properties
