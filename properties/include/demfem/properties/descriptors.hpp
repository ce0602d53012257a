#pragma once
// Pore-space descriptors of a binary image (paper §5, issue 16; definitions in docs/research/properties.md §4,
// chosen because they reproduce the paper's magnitudes). The pore phase is every voxel that is not solid;
// lengths are in voxels. The LBM permeability and tortuosity are not here yet.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "demfem/meshing/image.hpp"

namespace demfem::properties {

/// Pore voxels / all voxels (properties.md §4.1).
double porosity(const meshing::VoxelImage& image);

/// Pore-solid voxel faces inside the image per voxel of the image (properties.md §4.2: the paper's 0.16-0.24
/// per voxel are this count); 2/3 of it estimates the true area of an isotropic surface.
double specific_surface_area(const meshing::VoxelImage& image);

/// S2(r) = P(x and x + r e_a both pore) for r = 0 .. r_max, averaged over the three axes, non-periodic (each
/// axis counts the (n_a - r) n_b n_c pairs that fit in the image); S2(0) is the porosity (properties.md §4.7).
std::vector<double> two_point_correlation(const meshing::VoxelImage& image, std::size_t r_max);

/// l_I = sum (S2 - phi^2) and l_II = (sum (S2 - phi^2) r)^(1/2) over r = 0, 1, ... up to the first zero crossing of
/// S2 - phi^2 (trapezoidal rule; unnormalised, voxels: properties.md §4.7, the paper's l_I 0.7-1.2).
struct CharacteristicLengths {
  double first = 0, second = 0;
  std::size_t zero_crossing = 0;  ///< r at which S2 - phi^2 first reaches 0 (S2's last r if it never does)
};
CharacteristicLengths characteristic_lengths(const std::vector<double>& s2);

/// Gliding-box lacunarity of the pore phase at box side r (Allain & Cloitre 1991; properties.md §4.5): over all
/// (n - r + 1)^3 boxes, M = pore voxels in the box, lacunarity = <M^2> / <M>^2 (>= 1; 1 / phi at r = 1), and the
/// phase-symmetric normalisation (lacunarity - 1) phi / (1 - phi) in [0, 1], the value the paper plots.
struct Lacunarity {
  std::size_t box = 0;
  double value = 0, normalised = 0;
};
Lacunarity lacunarity(const meshing::VoxelImage& image, std::size_t box);
/// The same for several box sides, counting the pore voxels of the image once.
std::vector<Lacunarity> lacunarity(const meshing::VoxelImage& image, const std::vector<std::size_t>& boxes);

/// Box-counting dimension of the pore-solid interface (properties.md §4.4, PoreSpy's default): boxes of the
/// sides given tile the image from the origin (partial boxes at the far faces included), N(s) = boxes holding
/// both phases, D = the least-squares slope of ln N against ln(1/s). Sides: box_counting_sides of the image's
/// smallest dimension when empty.
struct FractalDimension {
  std::vector<std::size_t> sides;
  std::vector<std::size_t> boxes;  ///< N(s)
  double value = 0;
};
FractalDimension fractal_dimension(const meshing::VoxelImage& image, std::vector<std::size_t> sides = {});
/// PoreSpy's box sides for an image whose smallest dimension is `smallest`: numpy's unique(int(logspace(1,
/// log10(n), 10))), the last side n itself; powers of two up to n below 10.
std::vector<std::size_t> box_counting_sides(std::int64_t smallest);

/// Pore voxels joined through face neighbours to the face x = `face` (0 or nx - 1): 1 per wet voxel. The domain
/// is not periodic in x; in y and z it is where `periodic_sides` says so (the LBM's option). Shared by
/// succolarity (the flood from x = 0) and the LBM (the pore space joining both faces).
std::vector<std::uint8_t> wet_from_face(const meshing::VoxelImage& image, std::int64_t face, bool periodic_sides = false);

/// Succolarity along +x (de Melo & Conci 2013; properties.md §4.6): pore voxels wetted by a flood from the x = 0
/// face through face neighbours, boxes of side `box` (raster from the origin, partial boxes dropped), each with
/// its wet fraction OP and pressure PR = the depth of its centre from the face; sigma = sum OP PR / sum PR.
struct Succolarity {
  std::size_t box = 0;
  double value = 0;
  double wet_porosity = 0;  ///< wet pore voxels / all voxels (the pore space connected to the x = 0 face)
};
Succolarity succolarity(const meshing::VoxelImage& image, std::size_t box = 5);

}  // namespace demfem::properties
