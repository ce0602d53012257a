#pragma once
// Every DEM parameter with its default (seed Table 1, DESIGN.md §4), read from the `[dem]` table of a
// case file and from `--set key=value`; the list of keys lives in one place (parameters.cpp).
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "demfem/dem/laws/contact_laws.hpp"
#include "demfem/dem/laws/linear_contact.hpp"
#include "demfem/dem/laws/parallel_bond.hpp"

namespace demfem {
class CaseDocument;
}

namespace demfem::dem {

/// L in k = E A / L: the paper's centre distance at creation, or PFC5+'s radius sum (dem-model.md §1.3).
enum class StiffnessLength { kCreationDistance, kRadiusSum };

/// Which pairs are bonded at the start and with what section (issue 13): the necks of the solid, each with
/// the area its two spheres share (meshing/solid_network.hpp; the model's sphere CSV needs its bond network),
/// or every pair within bond_gap with A = pi min(R)^2 (PFC ball-ball, the paper's rule).
enum class BondRule { kSolidNeck, kSurfaceGap };

/// Physics of the engine (particles, laws, time step, neighbour search).
struct EngineParams {
  ParallelBondParams bond;
  /// Linear group of the parallel-bond model (Table 1: mu = 0.577); kept by a bond after it breaks.
  LinearContactParams bonded_linear{2e6, 1.0, 0.577, 0.5, 0.5};
  /// The contact law of sphere-wall contacts and of contacts created during loading, and every law's
  /// parameters (contact_laws.hpp); the default is Table 1's linear contact (mu = 0).
  ContactLaws contact;
  BondRule bond_rule = BondRule::kSolidNeck;
  double bond_gap = 0.1;               ///< surface_gap rule: pairs with surface gap <= this are bonded at the start
  double contact_reference_gap = 0.1;  ///< g_r: a new or wall contact is active while its gap <= g_r
  double density = 2700;
  double mass_scale = 1.0;     ///< multiplies every mass and moment of inertia
  /// Density scaling for quasi-static runs: a sphere smaller than this gets the mass and moment of inertia of
  /// a sphere of this radius. The stable step grows with the lightest sphere (dt ~ r for k ~ r, m ~ r^3), the
  /// equilibrium does not depend on masses; 0 = off. The quasi-static index tells whether the run stayed slow.
  double min_mass_radius = 0.0;
  /// Density scaling by the stable step, for quasi-static runs whose records are held at rest: every sphere
  /// whose translation or rotation has a stable step below this quantile of the spheres' gets the mass or moment
  /// of inertia that brings it up to the quantile's (DemSystem::initialize), so the time step is time_step_safety
  /// x that instead of x the lightest sphere's. 0 = off; min_mass_radius applies first. The equilibria do not
  /// depend on masses; the loading rate follows the heavier density (the wave transit time).
  double density_scaling_quantile = 0.0;
  double local_damping = 0.0;  ///< alpha of Cundall's local damping (dem-model.md §1.6), off by default
  StiffnessLength stiffness_length = StiffnessLength::kCreationDistance;
  double time_step = 0.0;  ///< 0: safety * stable limit; otherwise refused above the limit
  double time_step_safety = 0.8;
  /// For stability studies (issue 18): time_step may exceed the stable estimate and time_step_safety may reach
  /// kMaxStepBeyondEstimate; a run that goes unstable is stopped by the integrator's blow-up checks (RunError).
  bool time_step_beyond_estimate = false;
  static constexpr double kMaxStepBeyondEstimate = 10.0;
  double skin = 0.0;  ///< neighbour skin; 0: 0.2 x mean radius

  void validate() const;
};

enum class LateralBoundary { kFree, kWalls, kPeriodic };

/// How the loading plates hold the sample (DESIGN.md §5 boundary conditions): roller = frictionless walls;
/// clamped = the spheres touching a plate at the start move rigidly with it (no sliding, no rotation).
enum class Plates { kRoller, kClamped };

/// Uniaxial compression driver (DESIGN.md §4).
struct CompressionParams {
  LateralBoundary lateral_boundary = LateralBoundary::kFree;
  Plates plates = Plates::kRoller;
  double loading_velocity = 0.0;        ///< top-wall speed; 0: from the wave transit time
  double loading_transit_times = 10.0;  ///< default loading reaches the target strain in this many transit times
  double bottom_wall = std::numeric_limits<double>::quiet_NaN();  ///< z of the bottom wall; NaN: below the spheres
  double top_wall = std::numeric_limits<double>::quiet_NaN();     ///< z of the top wall; NaN: above the spheres
  double modulus_strain_from = std::numeric_limits<double>::quiet_NaN();  ///< NaN: 0.25 x target strain
  double modulus_strain_to = std::numeric_limits<double>::quiet_NaN();    ///< NaN: 0.75 x target strain
  int stress_rows = 200;                                                  ///< rows of stress_strain.csv over the run
  /// Quasi-static records: at every record strain the top plate stops and the sample relaxes until it is at
  /// rest to hold_tolerance: the motion still to come (the RMS spread of the spheres' z over a window of half a
  /// transit time, extrapolated geometrically from the last two windows) is at most tol x their RMS z
  /// displacement and the plate forces balance to tol (|F_top + F_bottom| <= tol max|F|); at most
  /// hold_transit_times transit times, with kinetic damping.
  /// Control points and frames are recorded then. Off: recorded in passing, interpolated between steps.
  /// 0.005 (session 14): with the dashpots held at 0.02 the bcc's first record lay 22 % short of its equilibrium
  /// (P2 0.028 against 0.036 at 0.002); without them, 0.005 records what 0.002 does to 0.001 in the discrepancy of
  /// fcc, bcc and sandstone, in 37 % and 22 % fewer steps than the old default on fcc and bcc, 15 % more on sandstone.
  bool record_hold = true;
  double hold_tolerance = 0.005;
  double hold_transit_times = 20.0;
  /// Keep the linear dashpots during the holds (DemSystem::set_linear_dashpots); off, a hold relaxes by kinetic
  /// damping alone at the undamped sample's stable step.
  bool hold_dashpots = false;
  /// A new contact closes a pore when the bond path between its spheres exceeds this x their distance.
  double pore_closing_ratio = 3.0;
  /// A cluster of spheres joined by intact bonds is a fragment when it holds at least this share of all spheres
  /// (smaller ones are debris); counted at every record (paper §4.4).
  double fragment_share = 0.01;

  void validate() const;
};

struct DemParameters {
  EngineParams engine;
  CompressionParams compression;
};

/// Sets one parameter from its textual value (a TOML value: 2e6, true, "radius_sum");
/// throws InputError for an unknown key or a value of the wrong type.
void set_parameter(DemParameters& params, const std::string& key, const std::string& value_text);

/// Applies `key=value` overrides in order (the form of `--set`).
void apply_overrides(DemParameters& params, const std::vector<std::string>& assignments);

/// Sets the keys of the case's `[dem]` table (absent table: nothing changes); unknown keys are errors.
void read_dem_table(DemParameters& params, const CaseDocument& document);
/// The same for the case file at case_path (`demfem dem --case`).
void load_case_parameters(DemParameters& params, const std::string& case_path);

/// All parameters by key (for run.json).
nlohmann::json to_json(const DemParameters& params);

/// Every accepted key, in documentation order.
std::vector<std::string> parameter_keys();

/// The keys of the moduli a run of params uses (the bond's, its linear group's and the selected contact law's):
/// scaling them all by one factor scales every force (the validation's modulus calibration).
std::vector<std::string> modulus_keys(const DemParameters& params);

}  // namespace demfem::dem
