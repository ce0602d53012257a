#include "demfem/properties/voxelize.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>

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

std::vector<std::pair<double, std::string>> dem_frames(const std::string& dem_dir) {
  const std::filesystem::path pvd = std::filesystem::path(dem_dir) / "dem.pvd";
  if (!std::filesystem::exists(pvd))
    throw InputError(fmt::format("{}: no DEM frames (dem.pvd): run `demfem dem ... --out {} --record-strains ...` first",
                                 dem_dir, dem_dir));
  std::vector<std::pair<double, std::string>> frames = vtk::read_pvd(pvd.string());
  for (auto& [strain, file] : frames) file = (std::filesystem::path(dem_dir) / file).string();
  return frames;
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

}  // namespace demfem::properties
