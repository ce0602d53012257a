#pragma once
// Quasi-static uniaxial compression between a fixed bottom wall and a top wall moving down (paper §2.1
// and §3, DESIGN.md §4): roller or clamped plates, loading rate from the wave transit time, stress from the
// plate forces over the loaded area, Young's modulus by the paper's two-point formula, control-point
// motion, contact onset and pore closing, checkpoints.
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "demfem/common/sphere_csv.hpp"
#include "demfem/dem/bond_graph.hpp"
#include "demfem/dem/parameters.hpp"
#include "demfem/dem/system.hpp"

namespace demfem::dem {

struct CompressionRequest {
  std::vector<Sphere> spheres;
  /// The bonds and plate faces of the solid (rows of `spheres`), needed by bond_rule = solid_neck: the bottom
  /// faces press on the bottom wall, the top ones on the top wall.
  BondNetwork network;
  DemParameters params;
  double target_strain = 0;                      ///< run until the top wall has compressed the sample this much
  std::vector<double> record_strains;            ///< control points and frames at these strains (the target is added)
  std::vector<Vec3> control_points;              ///< voxel coordinates
  std::vector<std::string> control_point_names;  ///< column `point` of points.csv; empty: 0, 1, ...
  /// The sphere (row of `spheres`) each control point moves with, where the caller knows which sphere's part
  /// of the solid holds it (meshing/solid_network.hpp); empty: carrier_sphere decides.
  std::vector<std::int32_t> control_point_carriers;
  std::string out_dir;                           ///< frames go to out_dir/frames; empty: no files
  bool progress = false;                         ///< report progress on stderr for runs longer than a few seconds
};

/// One row of stress_strain.csv.
struct StressStrainRow {
  std::int64_t step = 0;
  double time = 0, strain = 0, stress_zz = 0;  ///< stress compression positive
  double top_force_z = 0, bottom_force_z = 0;  ///< z-force the sample exerts on each plate
  double kinetic_energy = 0, elastic_energy = 0;
  std::int64_t bonds_intact = 0, bonds_broken = 0, contacts = 0;
  std::int64_t pore_closing_contacts = 0;  ///< pairs that have formed a pore-closing contact so far
};

/// A pair of spheres without an initial bond seen in contact for the first time (contacts are checked
/// whenever a row of stress_strain.csv is recorded).
struct ContactEvent {
  std::int64_t step = 0;
  double strain = 0;
  PairKey pair;   ///< engine sphere numbers (CompressionRun::sphere_rows gives their input rows)
  Vec3 location;  ///< contact point: middle of the gap on the line of centres
  double centre_distance = 0;
  /// The shortest path between the two through the initial bond graph exceeds pore_closing_ratio x
  /// centre_distance (or does not exist): the contact closes a pore rather than a gap within one grain.
  bool pore_closing = false;
};

/// How the sample stood when a record strain was recorded (CompressionParams::record_hold).
struct RecordState {
  double strain = 0;
  std::int64_t step = 0;
  std::int64_t hold_steps = 0;  ///< steps the plate stood still before recording (0: recorded in passing)
  bool converged = true;        ///< the hold reached hold_tolerance (false: it ran out of hold_transit_times)
  double quasi_static_index = 0;  ///< kinetic / elastic energy
  double force_imbalance = 0;     ///< |F_top + F_bottom| / max(|F_top|, |F_bottom|)
  /// Motion still to come when recorded, relative: the RMS spread of the spheres' z over the last hold window over
  /// their RMS z displacement, extrapolated by the shrinking of the spread from the window before (compression.cpp).
  double motion = 0;
  double stress_zz = 0;           ///< as in stress_strain.csv
  std::int64_t bonds_broken = 0;
  /// Clusters joined by intact bonds holding at least fragment_share of the spheres (intact_bond_clusters), and
  /// the share of the spheres in the largest.
  std::int64_t fragments = 0;
  double largest_fragment_share = 0;
};

/// Displacement of one control point at one recorded strain.
struct PointRecord {
  std::int32_t point = 0;
  double strain = 0;
  Vec3 displacement;
};

/// Reads control points from a CSV with header `x,y,z` (voxel coordinates, one point a line);
/// throws InputError naming the file and line for anything else.
std::vector<Vec3> read_control_points(const std::string& path);

/// The sphere that carries a control point (DESIGN.md §4): the largest sphere containing it, else the
/// sphere with the nearest centre; ties go to the lower index.
std::size_t carrier_sphere(const std::vector<Sphere>& spheres, const Vec3& point);

/// Rigid motion of a point with its carrier sphere: u(p) = u_c + theta x (p - c) (DESIGN.md §4), with c
/// the initial centre, u_c the centre's displacement and theta its accumulated rotation.
Vec3 control_point_displacement(const Vec3& point, const Vec3& initial_centre, const Vec3& centre_displacement,
                                const Vec3& rotation);

/// Two-point modulus E = (stress_2 - stress_1) / (strain_2 - strain_1) with both stresses interpolated
/// linearly in the rows; throws RunError if the rows do not cover the window.
double two_point_modulus(const std::vector<StressStrainRow>& rows, double strain_from, double strain_to);

/// Young's modulus of a run by the paper's two-point formula over its window (DESIGN.md §4).
struct ModulusMeasure {
  double strain_from = 0, strain_to = 0;
  bool from_held_records = false;  ///< the equilibrium states at the records, else the stress_strain.csv rows
  std::optional<double> value;     ///< Pa; empty until the run is finished past strain_to
};

/// How a run's sample failed (paper §4.4): the peak of the stress rows, the residual stress (their mean over the
/// last tenth of the strain reached), the bonds broken by mode, and the fragments at the end (intact_bond_clusters).
struct FailureSummary {
  double peak_stress = 0, peak_strain = 0, residual_stress = 0, final_strain = 0;
  std::int64_t bonds = 0, broken_tension = 0, broken_shear = 0;
  std::int64_t fragments = 0;
  double largest_fragment_share = 0;
};
/// The summary as run.json and the fracture summary report it (the bonds broken in all and by mode).
nlohmann::json to_json(const FailureSummary& f);

class CompressionRun {
 public:
  /// Builds the sphere system, bonds, walls (or periodic x/y) and the loading; throws InputError on bad input.
  explicit CompressionRun(const CompressionRequest& request);
  ~CompressionRun();

  /// Advances until the target strain or until max_steps more steps have run; true when finished.
  bool run(std::int64_t max_steps = -1);
  bool finished() const { return finished_; }

  /// Writes the engine and driver state; `restore` on a run built from the same request continues bit for bit.
  void save_checkpoint(const std::string& path) const;
  void restore(const std::string& path);

  /// stress_strain.csv, points.csv, breaks.csv, run.json and dem.pvd in out_dir.
  void write_outputs() const;
  /// Removes the frames this run wrote since it was built or restored: a run that failed (a blow-up) leaves no
  /// frame that reads as a result.
  void discard_new_frames();

  const DemSystem& system() const { return *system_; }
  DemSystem& system() { return *system_; }
  /// The row in CompressionRequest::spheres of each engine sphere: the engine numbers the spheres in
  /// spatial_order, and the outputs name spheres by these rows.
  const std::vector<std::int32_t>& sphere_rows() const { return sphere_rows_; }
  const std::vector<StressStrainRow>& rows() const { return rows_; }
  const std::vector<PointRecord>& point_records() const { return point_records_; }
  const std::vector<RecordState>& record_states() const { return record_states_; }
  double strain() const;
  double loading_velocity() const { return loading_velocity_; }
  double sample_height() const { return height_; }
  double loaded_area() const { return area_; }
  /// The first contact without an initial bond, and the first pore-closing one; empty until they form.
  const std::optional<ContactEvent>& first_contact() const { return first_contact_; }
  const std::optional<ContactEvent>& first_pore_closing_contact() const { return first_pore_closing_; }
  /// Spheres held by the bottom and the top plate (clamped plates; empty for roller plates).
  const std::vector<std::int32_t>& bottom_plate_spheres() const { return bottom_plate_spheres_; }
  const std::vector<std::int32_t>& top_plate_spheres() const { return top_plate_spheres_; }
  ModulusMeasure modulus() const;
  FailureSummary failure() const;
  /// Summary for run.json (parameters, time step, modulus, quasi-static index, contact onset, counts, timing).
  nlohmann::json summary() const;

 private:
  void clamp_plate_spheres(double bottom, double top);
  void set_loaded_area(double bottom, double top);
  void set_affine_modulus();
  /// The largest surface gap at which a sphere touches a plate plane: the contact reference gap g_r, the range
  /// of the sphere-wall contact, plus 1e-9 x the sample height for round-off.
  double plate_reach() const;
  double plate_force_z(std::size_t wall, const std::vector<std::int32_t>& plate_spheres) const;
  void classify_new_contacts();
  void record_row();
  void record_strain_crossings(double previous_strain);
  /// Control points, frame and record state at the current state for record strain `target`.
  void record_state(double target, std::int64_t hold_steps, bool converged, double motion);
  /// Plate-force imbalance and kinetic over elastic energy now (RecordState).
  std::pair<double, double> equilibrium_measures() const;
  /// The state for record strain `target` now, with the given hold (RecordState).
  RecordState record_now(double target, std::int64_t hold_steps, bool converged, double motion) const;
  /// Mean of the two plates' loads over the loaded area, compression positive.
  double stress_zz() const;
  /// One check of a hold: widens the spheres' z range of the window; at the window's end returns the motion
  /// measure (RecordState::motion) and starts a new window, otherwise a negative number.
  double hold_check(bool window_end);
  void update_control_displacements(std::vector<Vec3>& out) const;
  void write_frame(double strain);

  CompressionRequest request_;  // its spheres in spatial_order
  std::vector<std::int32_t> sphere_rows_;
  std::unique_ptr<DemSystem> system_;
  std::size_t bottom_wall_ = 0, top_wall_ = 1;
  std::vector<std::size_t> carriers_;
  std::vector<std::int32_t> bottom_plate_spheres_, top_plate_spheres_;
  BondGraph initial_bonds_;
  std::vector<double> record_strains_;
  double height_ = 0, area_ = 0, top_wall_start_ = 0;
  std::size_t spheres_off_load_path_ = 0;  ///< spheres of clusters that touch at most one plate
  bool bonds_span_plates_ = false;         ///< a path of initial bonds joins the plates
  double affine_modulus_ = 0;              ///< the initial bonds' affine (Voigt) axial modulus, set_affine_modulus
  double loading_velocity_ = 0, ramp_time_ = 0, transit_time_ = 0;
  std::int64_t row_interval_ = 1;
  std::vector<Vec3> previous_displacements_, current_displacements_;  // per step, reused
  // Driver state saved in checkpoints.
  std::vector<StressStrainRow> rows_;
  std::vector<PointRecord> point_records_;
  std::vector<std::pair<double, std::string>> frames_;
  std::size_t frames_before_this_run_ = 0;  // frames_ restored from a checkpoint (not saved)
  std::uint64_t next_record_ = 0;
  std::vector<RecordState> record_states_;
  bool holding_ = false;           // the plate stands at record_strains_[next_record_]
  std::int64_t hold_start_step_ = 0;
  double hold_kinetic_ = 0, hold_previous_motion_ = 0;
  std::vector<double> hold_low_z_, hold_high_z_;  // the spheres' z range in the current hold window
  std::vector<PairKey> contacts_seen_;  // every pair found in contact so far, sorted
  std::optional<ContactEvent> first_contact_, first_pore_closing_;
  std::int64_t pore_closing_contacts_ = 0;
  std::vector<double> break_strains_;  // the strain at the end of the step each bond broke in (breaks.csv)
  bool finished_ = false;
  // Not part of the result: timing and progress.
  double wall_seconds_ = 0;
  double last_progress_ = 0;
  std::string restarted_from_;
};

}  // namespace demfem::dem
