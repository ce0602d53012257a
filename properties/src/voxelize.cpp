#include "demfem/properties/voxelize.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>

#include "demfem/common/error.hpp"
#include "demfem/common/vtk_reader.hpp"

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
  meshing::VoxelImage image = meshing::make_image({grid.dims[0], grid.dims[1], compressed_layers(grid, strain)});
  const std::int64_t nx = image.nx(), ny = image.ny(), nz = image.nz();
  for (std::size_t s = 0; s < frame.radii.size(); ++s) {
    const double r = frame.radii[s] + growth, r2 = r * r;
    double c[3];
    for (int a = 0; a < 3; ++a) c[a] = frame.centres[3 * s + a] - double(grid.lower[a]);
    // The voxels whose centres (i + 1/2) can lie within r of the centre.
    const auto first = [&](int a) { return std::max<std::int64_t>(0, std::int64_t(std::ceil(c[a] - r - 0.5))); };
    const auto last = [&](int a, std::int64_t n) { return std::min<std::int64_t>(n - 1, std::int64_t(std::floor(c[a] + r - 0.5))); };
    for (std::int64_t k = first(2); k <= last(2, nz); ++k)
      for (std::int64_t j = first(1); j <= last(1, ny); ++j)
        for (std::int64_t i = first(0); i <= last(0, nx); ++i) {
          const double dx = double(i) + 0.5 - c[0], dy = double(j) + 0.5 - c[1], dz = double(k) + 0.5 - c[2];
          if (dx * dx + dy * dy + dz * dz <= r2) image.data[image.index(i, j, k)] = 1;
        }
  }
  return image;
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
