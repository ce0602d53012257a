#pragma once
// A validation case (cases/<name>.toml): where the voxel solid comes from, the control points and
// the sphere-model parameters. Tables owned by other modules ([dem], [fem], [mesh], [loading],
// [tolerances]) are only checked for being tables here; each module validates its own keys.
#include <array>
#include <optional>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "demfem/common/case_point.hpp"
#include "demfem/meshing/generators.hpp"
#include "demfem/meshing/image.hpp"
#include "demfem/meshing/sphere_model.hpp"
#include "demfem/properties/voxelize.hpp"

namespace demfem {
class CaseDocument;
}

namespace demfem::validation {

struct GeometrySpec {
  enum class Source { kGenerator, kFile } source = Source::kGenerator;
  std::string lattice;                 // generator: "fcc" or "bcc"
  int size = 100;                      // generator: unit-cell edge in voxels
  meshing::FccRadii fcc;
  meshing::BccRadii bcc;
  std::string path;                    // file: absolute after loading
  meshing::ReadOptions read;           // file: dims and phase selection
  double voxel_size_m = 0;             // 0 = unknown
  std::map<std::string, double> predicted_contact_strain;
};

using ControlPoint = CasePoint;

/// [loading]: the strain levels both models are compared at and the plate boundary condition.
struct LoadingSpec {
  std::vector<double> strains;         // default 0, 0.005, ..., 0.1; non-negative, increasing
  std::string boundary = "roller";     // "roller" (DESIGN.md §5 default) or "clamped"
};

/// [tolerances]: the pass criteria; an unset figure is reported but not judged.
struct Tolerances {
  double pre_contact_rel_rms_uz = -1;
  double rel_rms_uz = -1;
  double max_abs_uz = -1;
};

/// [section]: the cross-section of section_uz.png, the plane axis = position (voxel units).
struct SectionSpec {
  int axis = 1;                        // 0 x, 1 y, 2 z
  double position = -1;                // negative: the middle of the image
};

/// [reference_check]: the FEM discretisation-error estimate stated in every summary (issue 5 §2). The
/// reference is solved again on a mesh whose sizes are `mesh_scale` times the case's (above 1 coarser, below
/// 1 finer); the difference at the control points, divided by |mesh_scale^order - 1| (Richardson),
/// estimates the reference's own error.
/// When the estimate is above a tenth of the case tolerance the run refines (issue 13 item 2): the finer of two
/// solves becomes the reference, with its own estimate (the pair's difference times r^p / (1 - r^p)), and while
/// that is not enough a mesh another factor finer is solved, at most max_refinements times and up to max_dofs;
/// a verdict that would still stand on an unconverged reference is not given.
struct ReferenceCheck {
  double mesh_scale = 1.5;             // > 0 and not 1; 0 = no check
  double order = 2;                    // convergence order assumed for the point displacements (> 0)
  int max_refinements = 2;             // meshes down to min(mesh_scale, 1 / mesh_scale)^max_refinements times the check pair's finer
  double max_dofs = 2e6;               // no refinement whose mesh would exceed this many DoFs (estimated)
};

/// [sweep] of `validate CASE --sweep`: DEM sphere models and FEM meshes and degrees. Every sphere
/// model starts from the case's [spheres] and changes the keys its entry names; every mesh scales the
/// case's [mesh] sizes. The finest mesh at the highest degree is the reference of the sweep.
struct SweepSpec {
  std::vector<meshing::SphereModelParams> spheres;
  std::vector<double> mesh_scales{2.0, 1.5, 1.0};
  std::vector<int> degrees{1, 2};
  bool from_table = false;  // the case has a [sweep] table (else these defaults, which the run says it uses)
};

/// [spheres] auto: the sphere model chosen for the image (meshing::choose_sphere_model) instead of given. The
/// default for file-based cases whose [spheres] names none of eps, r_max, r_min.
struct SphereAuto {
  bool enabled = false;
  double spheres_per_solid_voxel = meshing::kAutoSpheresPerSolidVoxel;  // the sphere budget
};

/// [crops] of `validate CASE --crops` (issue 13 item 5): `count` cubes of edge `size` voxels at seeded random
/// origins inside the case's image (or its geometry.crop), each validated as a case of its own; the control
/// points keep their fractional positions in the box.
struct CropsSpec {
  int count = 8;
  int size = 100;
  std::uint64_t seed = 1;
  bool frames = false;      // each crop's ParaView frames (the FEM's .vtu series is a third of a 100^3 crop's FEM time)
  bool from_table = false;  // the case has a [crops] table (else these defaults, which the run says it uses)
};

/// [properties] (issue 16): the DEM states at these strains voxelised (demfem voxelize) and measured (demfem
/// properties) beside the case's own image; off without the table.
struct PropertiesSpec {
  bool enabled = false;
  std::vector<double> strains;   // each one of [loading] strains; 0 is always measured
  std::string measure;           // comma-separated property names; empty: all
  properties::VoxelizeOptions voxelize;  // voxel_rule, sphere_growth, lbm_walls (properties/voxelize.hpp)
};

/// [fracture] (issue 18, paper §4.4): the case is a DEM fracture run, not a DEM-FEM comparison. The DEM
/// compresses the sample through [loading] strains (its frames) to the last one, continuously ([dem]
/// record_hold = false); the peak is checked against the same run at half the loading rate and at half the
/// time step. The paper's figures (`paper`, any names) are reported beside the run's.
struct FractureSpec {
  bool enabled = false;
  bool convergence_check = true;
  /// Largest relative change of the peak stress that halving the loading rate or the time step may make for
  /// the peak to count as converged (judged; above it the run is not judged, exit 4).
  double peak_tolerance = 0.05;
  /// The loading is slowed by half while the peak still moves by more than peak_tolerance, at most this often.
  int max_rate_halvings = 4;
  std::map<std::string, double> paper;
};

/// [stability] (issue 18): what `validate CASE --stability` sweeps to find where each method fails. Every DEM run
/// compresses to strain_to (the case's strains up to it) at the case's loading velocity; each knob is swept from
/// its safe end towards failure. Empty lists take defaults from the case's own settings (stability.cpp).
struct StabilitySpec {
  double strain_to = 0.02;
  /// Time step as a multiple of the engine's stable estimate (dem.time_step_safety), beyond it allowed.
  std::vector<double> time_step_factors{0.8, 1.2, 1.6, 2.0, 2.4, 2.8, 3.2, 4.0};
  /// Loading over this many P-wave transit times to the case's last strain (dem.loading_transit_times).
  std::vector<double> loading_transit_times;
  /// Table 1's damping ratio beta of every linear contact and bond (normal and shear together).
  std::vector<double> damping_ratios{0.7, 0.5, 0.3, 0.2, 0.1, 0.05, 0.02, 0.0};
  std::vector<double> eps;  // the sphere model's relaxation, the case's r_max and r_min
  /// Element quality: the case's mesh sizes at these CGAL cell radius-edge bounds, without the sliver
  /// optimisers (perturb, exude), beside the case's own mesh.
  std::vector<double> radius_edge_ratios{3.0, 6.0, 12.0};
  /// The FEM reference: the case's mesh sizes times this, at degree 2.
  double fem_reference_scale = 0.5;
  /// The largest rel. RMS u_z a numerical knob may move the control points from its safe end (DEM) or the FEM
  /// reference (FEM); negative: a tenth of tolerances.rel_rms_uz (0.01 without one).
  double numerical_tolerance = -1;
  bool from_table = false;
};

struct Case {
  std::string name;
  std::string file;                    // the case file it came from
  GeometrySpec geometry;
  std::vector<ControlPoint> points;    // in file order
  std::optional<double> point_clearance;  // [points] clearance (voxels); unset: control_point_clearance's default
  meshing::SphereModelParams spheres;
  SphereAuto spheres_auto;
  LoadingSpec loading;
  Tolerances tolerances;
  SectionSpec section;
  ReferenceCheck reference_check;
  SweepSpec sweep;
  CropsSpec crops;
  PropertiesSpec properties;
  FractureSpec fracture;
  StabilitySpec stability;
};

/// Reads and checks the validation's tables of a case: unknown keys, wrong types, a missing image, a NaN or
/// negative parameter, a point outside the image box are InputErrors naming the file and the key.
Case load_case(const CaseDocument& document);
Case load_case(const std::string& path);

/// The voxel image of a case (generated or read).
meshing::VoxelImage case_image(const Case& c);

/// A control point in pore, or in the solid nearer than `clearance` to the pore (the point to the nearest pore
/// voxel, as a cube; the outside of the image counts as pore), moves to the centre of the nearest solid voxel at
/// least this many voxels from the pore (voxel centre to the nearest pore voxel's centre), or of the nearest
/// solid voxel where none is that deep (then a point in the solid stays).
inline constexpr std::uint32_t kPointDepth = 2;
/// The largest clearance a moved point keeps: a voxel centre kPointDepth deep is at least 1.5 from every pore voxel.
inline constexpr double kMaxPointClearance = 1.5;

/// A control point resolved against the solid: where the user put it, or the voxel of kPointDepth (moved =
/// true, with why, the distance moved and that voxel's depth).
struct ResolvedPoint {
  ControlPoint point;                  // possibly moved (kPointDepth)
  std::array<double, 3> requested{};
  bool moved = false;
  bool in_pore = false;                // the requested point lies in a pore voxel
  double surface_distance = 0;         // of a requested point in the solid: its distance to the nearest pore voxel
  double moved_by = 0;
  double depth = 0;                    // of a moved point: its voxel's least distance to the pore
};
std::vector<ResolvedPoint> resolve_points(const std::vector<ControlPoint>& points, const meshing::VoxelImage& solid, double clearance);
/// Why a moved point moved: "in pore", or how far from the pore it lay.
std::string moved_reason(const ResolvedPoint& p);

/// The cases shipped in a folder (every *.toml), sorted by name.
std::vector<std::string> list_cases(const std::string& folder);

}  // namespace demfem::validation
