#pragma once
// Voxel image -> tetrahedral mesh with CGAL Mesh_3 (DESIGN.md §5, issue 4). CGAL stays inside
// src/image_mesher.cpp; this header is plain C++.
#include <string>

#include <nlohmann/json.hpp>

#include "demfem/meshing/image.hpp"
#include "demfem/meshing/tet_mesh.hpp"

namespace demfem {
class CaseDocument;
}

namespace demfem::meshing {

/// Mesh_3 criteria and options, voxel units. Defaults: fem-meshing.md §8b (fs = 3 gives ~110k
/// tets on a 100^3 image with ~75 % solid; facet_distance ~ fs/6, cell_size ~ 1.3 fs).
struct ImageMeshOptions {
  double facet_size = 3.0;
  double facet_distance = 0.5;
  double facet_angle_deg = 25.0;
  double cell_size = 4.0;
  double cell_radius_edge_ratio = 3.0;
  /// Protect the box edges and the curves where the solid meets the box faces, so the loaded
  /// faces are planar up to their true contact area (fem-meshing.md §1 note 5: 75 % -> 99 %).
  bool protect_box_features = true;
  double edge_size = 0.0;        // protected-curve sampling; 0 = facet_size
  /// Gaussian smoothing of the solid indicator (voxels, 0 = none); it fattens thin necks and
  /// raises E_eff by ~8 % at sigma = 1 (fem-meshing.md §8a), so it is off by default.
  double smoothing_sigma = 0.0;
  bool perturb = true;           // perturb_mesh_3 + exude_mesh_3 with sliver_bound (§1 note 3)
  bool exude = true;
  double sliver_bound_deg = 5.0;
  double optimiser_time_limit_s = 120.0;
  unsigned seed = 0;             // CGAL's random generator: same seed, same mesh
  double plane_tolerance = 1e-3; // snapping onto the box planes (§2 "Boundary ids")
};
nlohmann::json to_json(const ImageMeshOptions& options);

struct ImageMeshReport {
  MeshCleanup cleanup;
  MeshQuality quality;
  std::size_t protected_polylines = 0;
  unsigned seed = 0;             // the seed of the mesh returned
  unsigned attempts = 0;         // Mesh_3 runs it took (a failed finalize is meshed again with the next seed)
  double size_scale = 1;         // the sizes used, as a fraction of the options' (halved while the mesh misses the solid)
  double voxel_volume = 0;       // solid voxel count (the box is [0,n] in both models)
  double volume_ratio = 0;       // mesh volume / voxel volume
  double field_volume = 0;       // volume of the interpolated solid the mesh approximates (thin features: below the voxels')
  double refine_s = 0, perturb_s = 0, exude_s = 0, export_s = 0, wall_s = 0;
};
nlohmann::json to_json(const ImageMeshReport& report);

/// Meshes the solid (1) of the image over the box [0,nx]x[0,ny]x[0,nz]: voxel centres sit at
/// i + 0.5 (DESIGN.md §2), the solid indicator is interpolated trilinearly between them and
/// extended to the box faces by its edge values, and the box is the mesh boundary, so the FEM
/// box equals the DEM box (fem-meshing.md §1 note 2). The image should be cleaned first
/// (clean_solid); the mesh is then finalized (finalize_mesh: snapping, orientation, face-connected
/// component filter, boundary ids). Deterministic for a given seed. InputError for an image
/// without solid or invalid options; when the finalized mesh is unusable (a flat tet inside the solid)
/// the next seeds are tried, when its volume misses that of the interpolated solid by more than 3 % the sizes are halved (up to
/// five times, while the tets fit in memory), and RunError reports a mesh that none of these made usable.
TetMesh mesh_image(const VoxelImage& image, const ImageMeshOptions& options, ImageMeshReport* report = nullptr);

/// The CGAL version the mesher was built with (for run metadata).
std::string cgal_version();

/// Applies the case's `[mesh]` table (keys: facet_size, facet_distance, facet_angle, cell_size,
/// cell_radius_edge_ratio, protect_box_features, edge_size, smoothing_sigma, perturb, exude, sliver_bound,
/// optimiser_time_limit, seed, plane_tolerance) to options. An absent table leaves the options as they are; an
/// unknown key or a wrongly typed value is an InputError naming the file and the key.
void read_mesh_table(ImageMeshOptions& options, const CaseDocument& document);
/// The same for the case file at case_path (`demfem mesh --case`).
void load_mesh_options(ImageMeshOptions& options, const std::string& case_path);

}  // namespace demfem::meshing
