#include "demfem/properties/voxelize.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>
#include <fmt/ranges.h>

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

meshing::VoxelImage voxelize(const SphereFrame& frame, const SampleGrid& grid, double strain, double growth) {
  // The frame in the grid's coordinates (voxel (0,0,0) at the grid's lower corner), radii grown.
  std::vector<Sphere> spheres(frame.radii.size());
  for (std::size_t s = 0; s < spheres.size(); ++s)
    spheres[s] = {frame.centres[3 * s] - double(grid.lower[0]), frame.centres[3 * s + 1] - double(grid.lower[1]),
                  frame.centres[3 * s + 2] - double(grid.lower[2]), frame.radii[s] + growth};
  return meshing::voxelize_spheres(spheres, {grid.dims[0], grid.dims[1], compressed_layers(grid, strain)});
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
