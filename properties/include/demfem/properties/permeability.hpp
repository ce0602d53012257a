#pragma once
// Absolute permeability of a binary image by the lattice Boltzmann method (issue 16; docs/research/properties.md
// §0, §2, §6): D3Q19, two-relaxation-time collision with the magic parameter Lambda = 3/16 (so k does not depend
// on tau), halfway bounce-back on the solid and on the four side faces, a body force along x and periodic x, as
// the paper's set-up. Lattice units: voxel, time step, rest density 1.
#include <cstddef>
#include <functional>
#include <vector>

#include "demfem/common/sphere_csv.hpp"
#include "demfem/meshing/image.hpp"

namespace demfem::properties {

struct LbmOptions {
  double tau = 0;                   ///< symmetric relaxation time, nu = (tau - 1/2) / 3; 0: chosen from the pore space
  double force = 1e-6;              ///< body force density along x (Ma << 0.1 in pores of tens of voxels)
  double tolerance = 1e-6;          ///< converged when k changes by less than this (relative) over check_every steps
  double flux_tolerance = 1e-3;     ///< ... and the flux through every x plane is within this of their mean
  std::size_t check_every = 100;    ///< even (the AA pattern measures after an odd step)
  bool periodic_sides = false;      ///< y and z periodic too (sphere arrays); default: bounce-back side faces as the paper
  bool keep_velocity = false;       ///< return the steady velocity field (PermeabilityResult::velocity)
  bool single_precision = true;     ///< populations in float (as deviations from rest: digits kept); false: double
  std::size_t max_steps = 200000;
  /// The solid as a union of spheres (voxel units, the image's box [0, n]: voxel (i, j, k) is the unit cube at
  /// (i, j, k)), when it is known: links into the solid bounce back at the spheres' surfaces with the linear
  /// interpolation of Bouzidi, Firdaouss & Lallemand (2001) instead of halfway. Every solid voxel a link reaches
  /// must lie in a sphere and no pore voxel's centre in one (the image is the spheres' union by the centre rule);
  /// empty: halfway bounce-back, as the paper.
  std::vector<Sphere> wall_spheres;
  void validate() const;            ///< InputError naming the option
};

struct PermeabilityResult {
  double tau = 0;                    ///< the relaxation time used
  double permeability = 0;           ///< voxel^2: nu <u_x>_V / g, <>_V over every voxel of the image (solid: 0)
  double tortuosity = 0;             ///< <|u|> / <u_x> over the pore space (Duda, Koza & Matyka 2011)
  double percolating_porosity = 0;   ///< pore voxels joined to both x faces / all voxels (the LBM runs on these)
  double flux_nonuniformity = 0;     ///< max |Q - mean Q| / mean Q over the planes between x slices (link fluxes)
  std::size_t steps = 0;
  bool converged = false;            ///< both criteria met: k steady (tolerance) and the flux uniform (flux_tolerance)
  double relative_change = 0;        ///< of k over the last check_every steps
  double seconds = 0;                ///< of the time stepping
  double mflups = 0;                 ///< million fluid-cell updates per second
  double bytes_per_update = 0;       ///< memory traffic per fluid-cell update of the kernel (populations and links)
  double bytes_per_cell = 0;         ///< memory held per fluid cell
  std::vector<double> velocity;      ///< with keep_velocity: u (3 per image voxel, x fastest), 0 where no flow
  double warm_started = 0;           ///< the fraction of the cells that started from a given state's populations
  std::size_t interpolated_links = 0;  ///< with wall_spheres: links that bounce back at a sphere's surface
};

/// The populations at the end of a run, to start a run on a nearby pore space from (the DEM state at the next
/// strain): the steady flow is the same from any start, and a start near it settles in fewer steps.
struct LbmWarmStart {
  meshing::Dims dims{0, 0, 0};
  std::vector<std::int64_t> voxel;  ///< image index of each cell
  std::vector<float> deviation;     ///< 19 x cells (direction-major): incoming populations minus the rest weights
};

/// Runs the LBM to steady state; `progress` (when given) is called at every check with the step and k. A pore
/// space that does not join the x faces has k = 0 and no flow (tortuosity NaN), without iterating.
/// With `start`, a cell at a voxel (same x, y, z) that was fluid there starts from its populations, the others from
/// rest (images of the same nx, ny; a shorter or taller nz is fine); with `end`, the final populations are kept.
PermeabilityResult lbm_permeability(const meshing::VoxelImage& image, const LbmOptions& options = {},
                                    const std::function<void(std::size_t, double)>& progress = {},
                                    const LbmWarmStart* start = nullptr, LbmWarmStart* end = nullptr);

}  // namespace demfem::properties
