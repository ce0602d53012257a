#pragma once
// Validation lattices (paper §4.1, §4.2): one cubic unit cell of edge `size` voxels, spheres on
// lattice sites, voxel (i,j,k) solid iff its centre (i+0.5, j+0.5, k+0.5) lies in a sphere.
// Radii are fractions of the lattice constant a = size; the defaults are chosen (and the
// consequences computed) in lattice_geometry() and documented in cases/fcc.toml, cases/bcc.toml.
#include <string>
#include <vector>

#include "demfem/common/sphere_csv.hpp"
#include "demfem/meshing/image.hpp"

namespace demfem::meshing {

/// FCC: corners (C), top/bottom face centres (T/B) and side face centres (S), radii / a.
/// Load path T–C–S–C–B through overlapping necks; T–S and B–S start with a gap that closes
/// under compression (the paper's P1/P3 on T meeting P2/P4 on S, Fig. 18).
struct FccRadii {
  double corner = 0.45;
  double top_bottom_face = 0.285;
  double side_face = 0.395;
};

/// BCC: corners (enlarged, paper §4.2) and body centre, radii / a. The centre overlaps the
/// corners (necks); top and bottom corners start with a vertical gap that closes first.
struct BccRadii {
  double corner = 0.48;
  double centre = 0.42;
};

/// Lattice sites and radii in voxel coordinates for a cell of edge `size`.
std::vector<Sphere> fcc_sites(int size, const FccRadii& radii = {});
std::vector<Sphere> bcc_sites(int size, const BccRadii& radii = {});

/// Rasterises lattice spheres into a size^3 image.
VoxelImage rasterize_lattice(const std::vector<Sphere>& sites, int size);

/// A neighbouring pair of lattice sites and what the geometry predicts for it.
struct SitePair {
  std::string kind;          // e.g. "T-S"
  double centre_distance = 0;
  double surface_gap = 0;    // < 0: overlapping neck, > 0: open gap
  /// Strain at which the gap closes if the cell deformed affinely (u_z = -strain * z, no lateral
  /// motion) and the spheres stayed rigid: |(dx, dy, dz (1 - strain))| = r1 + r2. Only for gaps
  /// with a vertical component; -1 otherwise.
  double affine_contact_strain = -1;
};

/// Distinct neighbour relations of a lattice (one representative per kind, nearest distance first).
std::vector<SitePair> lattice_pairs(const std::vector<Sphere>& sites, const std::vector<std::string>& kinds);
std::vector<std::string> fcc_site_kinds(int size);
std::vector<std::string> bcc_site_kinds(int size);

}  // namespace demfem::meshing
