#pragma once
// The stages `validate CASE` and `validate CASE --sweep` share (DESIGN.md §5-§6, issue 5): one cleaned
// solid with its control points, a DEM model run on it, a FEM model run on it, and the comparison of
// two models at the control points. Only rank 0 holds the sample and runs the DEM; the FEM stage is
// collective over MPI.
#include <array>
#include <atomic>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "demfem/dem/compression.hpp"
#include "demfem/dem/parameters.hpp"
#include "demfem/fem/elasticity.hpp"
#include "demfem/meshing/image_mesher.hpp"
#include "demfem/meshing/self_contact.hpp"
#include "demfem/meshing/solid_cleaning.hpp"
#include "demfem/meshing/sphere_model.hpp"
#include "demfem/validation/case.hpp"
#include "demfem/validation/compare.hpp"
#include "pipeline.hpp"

namespace demfem::validation {

/// Displacements at the evaluation points, u[point][strain], one entry per case strain (strain 0: zero).
using PointSeries = std::vector<std::vector<std::array<double, 3>>>;

/// What both models are built from and report on (rank 0).
struct Sample {
  meshing::VoxelImage solid;
  meshing::SolidCleaningReport cleaning;
  std::vector<ResolvedPoint> control_points;
  std::vector<std::array<double, 3>> section_points;  // voxel centres on the section plane
  /// Control points, then section points: the points both models report. A series over them is split back
  /// by control_series and section_series, the one place that knows the order.
  std::vector<std::array<double, 3>> evaluation_points() const;
  PointSeries control_series(const PointSeries& u) const;
  PointSeries section_series(const PointSeries& u) const;
};

/// A validate run's case, read once from its resolved copy (the case file with --quick and --set applied):
/// the validation's tables (Case) and the DEM, mesh and FEM tables, each read by its module's reader from the
/// one document, with what the pipeline imposes from [loading] applied (the plates; the FEM's boundary and
/// strains). The case may not set those keys itself.
struct RunCase : Case {
  std::string resolved_path;
  dem::DemParameters dem;
  meshing::ImageMeshOptions mesh;
  fem::Problem fem;  // without points; the degree of [fem] (a sweep solves others)
  bool fem_vtu = true;
};

/// Starts a run: applies --threads, writes the resolved case (the case document with --quick and --set
/// applied) into the output folder on rank 0 and loads it on every rank. Collective.
RunCase resolve_case(const ValidateOptions& options);

/// What a validate run used: run_info() with the case file, the resolved case and the --set overrides.
nlohmann::json validate_run_info(const ValidateOptions& options, const std::string& resolved_path);

/// Cleans the case's solid (the rule both models share) and resolves the points; prints a note for every
/// control point moved out of the pore. Rank 0.
/// How near the solid's voxel surface a control point may stay ([points] clearance): by default the case's mesh
/// facet_distance for an image (the FEM's surface lies within it of the voxels', so a point nearer may lie
/// outside the mesh; at most kMaxPointClearance), 0 for a generated lattice (the paper's points, placed inside its spheres' voxels).
double control_point_clearance(const RunCase& c);

Sample prepare_sample(const RunCase& c);

struct DemModelRun {
  meshing::SphereModelParams sphere_params;
  std::size_t spheres = 0;
  double volume_loss = 0;
  nlohmann::json sphere_stats;  // the `spheres` command's statistics of this model
  std::vector<Sphere> model;  // the spheres, in voxel coordinates
  PointSeries u;
  /// Strain of the first pore-closing contact: one whose path through the initial bond graph is more than
  /// pore_closing_ratio times the spheres' distance (a pore closing, not two neighbours of one grain).
  double pore_closing_strain = -1;
  /// Two-point modulus over the comparison's linear window (Pa; NaN when the window is not covered).
  double effective_modulus = std::numeric_limits<double>::quiet_NaN();
  std::size_t bonds = 0;  // initial bonds
  std::int64_t steps = 0;
  nlohmann::json summary;   // the DEM driver's run.json, for the output only
  dem::FailureSummary failure;
  double spheres_s = 0, dem_s = 0;
  double wall_s() const { return spheres_s + dem_s; }
};

/// The case's sphere model: its [spheres] as given, or the one spheres.auto chooses for the sample's solid
/// (meshing::choose_sphere_model), with what was chosen and why for the summary. Rank 0.
meshing::SphereModelParams case_sphere_model(const Case& c, const Sample& sample, nlohmann::json& report);

/// While the FEM solves beside the DEM, the DEM leaves it a core; once `fem_done` is set the DEM takes every
/// core (the results do not depend on the thread count). Null: the DEM keeps the threads it started with.
struct DemThreads {
  const std::atomic<bool>* fem_done = nullptr;
  int while_fem = 1, after_fem = 1;
};

/// The sphere model of `params` on the sample and the DEM compression through every case strain, loaded
/// between the planes z = 0 and z = nz. out_dir empty: no DEM files. Rank 0.
DemModelRun run_dem_model(const RunCase& c, const meshing::SphereModelParams& params,
                          const Sample& sample, const std::string& out_dir, double modulus_window_end, const DemThreads& threads = {});

struct FemModelRun {
  meshing::ImageMeshOptions mesh_options;
  meshing::ImageMeshReport mesh_report;
  fem::Result result;
  PointSeries u;  // every rank; the requested points only
  /// Where the deformed solid first penetrates itself up to the largest case strain (rank 0, when asked):
  /// beyond it the linear FEM solution is no longer physical (issue 5 §3).
  std::optional<meshing::SelfContact> self_contact;
  std::size_t surface_triangles = 0;
  double mesh_s = 0, fem_s = 0, self_contact_s = 0;
  double wall_s() const { return mesh_s + fem_s + self_contact_s; }
};

/// The case's [mesh] options with every size multiplied by scale.
meshing::ImageMeshOptions scaled_mesh_options(const RunCase& c, double scale);

/// The CGAL mesh of the sample's solid, meshed on rank 0 and held by every rank.
struct SampleMesh {
  meshing::TetMesh mesh;
  meshing::ImageMeshOptions options;
  meshing::ImageMeshReport report;
  double mesh_s = 0;  // rank 0
};
SampleMesh mesh_sample(const Sample& sample, const meshing::ImageMeshOptions& options);  // collective

/// Solves the case's FEM problem on the mesh at `degree` (0: the case's) for every case strain at `points`
/// (given on rank 0). vtu_dir empty: no ParaView output. find_self_contact: the displacement is also
/// evaluated at every boundary vertex of the mesh and the first self-contact of the moving surface is
/// searched. The run's wall time includes the mesh's. Collective.
FemModelRun solve_fem_model(const RunCase& c, const SampleMesh& sample_mesh, int degree,
                            std::vector<std::array<double, 3>> points, const std::string& vtu_dir, bool find_self_contact = false);

/// The FEM solved on the union of the DEM's spheres (voxelised at voxel centres, cleaned and meshed like the
/// sample's solid), at the control points: issue 13 item 3's split of a DEM - FEM discrepancy into the sphere
/// model's geometry (voxel FEM against sphere FEM) and the bond network's mechanics (sphere FEM against DEM).
/// Returns the split for the summary on rank 0 ({"error": ...} when the union cannot be meshed or solved, which
/// does not fail the run). Collective.
nlohmann::json sphere_union_split(const RunCase& c, const Sample& sample, const DemModelRun& dem,
                                  const PointDisplacements& dem_u, const PointDisplacements& fem_u, double window_end);

/// The control-point part (the first sample.control_points.size() series) as a comparable model.
PointDisplacements control_point_displacements(const Case& c, const Sample& sample, const PointSeries& u);

/// The section-plane part (the series after the control points), named S0, S1, ...: the field both models give
/// on thousands of solid voxel centres, where the control points sample four.
PointDisplacements section_point_displacements(const Case& c, const Sample& sample, const PointSeries& u);

/// End of the pre-contact window: the smaller of the geometry's predicted contact strains (the lattices)
/// and the FEM's self-contact strain; the DEM's pore-closing strain when neither exists (negative
/// arguments: none; a negative result: no contact, the window is everything).
double pre_contact_window_end(const Case& c, double dem_contact_strain, double fem_self_contact_strain = -1);

/// One FEM solve of the reference search: its mesh sizes over the case's and the solution.
struct ReferenceLevel {
  double mesh_scale = 1;
  FemModelRun fem;
};

/// Richardson's estimate of the errors of two solves of one problem, on meshes of sizes h and r h (r < 1),
/// from their control-point difference d (rel. RMS of u_z, and the largest |difference| in voxels): with
/// u_h - u = C h^p, the coarse solve is d / (1 - r^p) off and the fine one r^p d / (1 - r^p).
struct PairError {
  double difference_rel_rms_uz = 0, difference_max_abs_uz = 0;
  double coarse_rel_rms_uz = 0, fine_rel_rms_uz = 0;
  double coarse_max_abs_uz = 0, fine_max_abs_uz = 0;
};
PairError pair_error(const PointDisplacements& coarse, const PointDisplacements& fine, double ratio, double order);

/// The FEM reference of a validation (DESIGN.md §6: no verdict against an unconverged reference; issue 13
/// item 2). levels[0] is the solve on the case's mesh; [reference_check] adds one at mesh_scale, and while the
/// finer of the two finest is estimated above `limit`, the mesh as many steps of min(mesh_scale, 1 / mesh_scale)
/// finer as the estimate needs (at most max_refinements steps, none beyond max_dofs; next_reference_step). The reference is the case's mesh when that is within the
/// limit, else the finest solve that is; `converged` false when none is (the finest is then the reference).
struct ReferenceSearch {
  std::vector<ReferenceLevel> levels;
  std::size_t reference = 0;     // index into levels
  bool checked = false;          // an error estimate exists
  bool converged = true;         // the reference's estimate is within the limit (or there is no limit)
  double limit = -1;             // a tenth of the case tolerance (negative: none)
  PairError error;               // of the last pair solved; its fine member is the finest level
  double reference_rel_rms_uz = 0, reference_max_abs_uz = 0;  // the estimated error of the reference
  std::string stopped_by;        // why the search stopped short of the limit, when it did
  const FemModelRun& fem() const { return levels[reference].fem; }
};
/// A solve of the reference search as the search's decisions see it.
struct LevelSize {
  double mesh_scale = 1;
  double dofs = 0;
};
/// The indices of the finest and the second finest of at least two levels.
std::pair<std::size_t, std::size_t> finest_pair(const std::vector<LevelSize>& levels);

/// What the search does after a pair is solved: adopt a level (reference, with its estimated error), and
/// either stop (converged, or `stopped_by` says why not) or solve the mesh refine_steps steps of the factor
/// below the finest (refine_to). `refinements`: steps already taken.
struct ReferenceStep {
  std::size_t reference = 0;
  double reference_rel_rms_uz = 0, reference_max_abs_uz = 0;
  int refine_steps = 0;
  double refine_to = 0;
  std::string stopped_by;
};
ReferenceStep next_reference_step(const std::vector<LevelSize>& levels, const PairError& error, double limit, const ReferenceCheck& rc,
                                  int refinements);

/// `first` is the solve on the case's mesh (with its ParaView output); later levels evaluate every point of
/// the sample and search their own self-contact, so that any of them can become the reference. Collective.
ReferenceSearch search_reference(const RunCase& c, const Sample& sample, FemModelRun first);

/// `validate CASE` for a case with [fracture] (fracture.cpp): the DEM alone, past its peak, with the peak's
/// convergence in loading rate and time step. Returns kExitOk when converged (or not checked), else kExitNotJudged.
int validate_fracture(const ValidateOptions& options, const RunCase& c, double t_start);

/// A sweep or crops run refuses a fracture case: `mode` names the option.
void refuse_fracture_case(const RunCase& c, const std::string& mode);

/// The search as the summary reports it (fem.discretisation_error).
nlohmann::json to_json(const ReferenceSearch& search, const Case& c);

}  // namespace demfem::validation
