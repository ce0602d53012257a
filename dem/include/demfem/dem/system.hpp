#pragma once
// The DEM engine: spheres (structure of arrays), plane walls, optional periodic x/y, parallel bonds on
// the initial contacts, linear contacts found by a cell-list neighbour search with a skin, and a
// velocity-Verlet integrator whose results do not depend on the thread count (DESIGN.md §4, §8).
#include <algorithm>
#include <cstdint>
#include <iosfwd>
#include <string>
#include <array>
#include <vector>

#include "demfem/common/bond_network.hpp"
#include "demfem/common/sphere_csv.hpp"
#include "demfem/dem/laws/linear_contact.hpp"
#include "demfem/dem/laws/parallel_bond.hpp"
#include "demfem/dem/parameters.hpp"
#include "demfem/dem/vec3.hpp"

namespace demfem::dem {

/// Spheres as parallel arrays; index = position in the input sphere list.
struct Particles {
  std::vector<Vec3> position;  ///< unwrapped (periodic images are handled per pair)
  std::vector<Vec3> initial_position;
  std::vector<Vec3> velocity;  ///< full-step velocity after step()
  std::vector<Vec3> angular_velocity;
  std::vector<Vec3> rotation;  ///< accumulated rotation vector, sum of omega dt
  std::vector<Vec3> force;     ///< contact force at the current positions
  std::vector<Vec3> torque;
  std::vector<double> radius, inv_mass, inv_inertia, mass, inertia;
  std::vector<std::uint8_t> prescribed;  ///< 1: moves with its velocity, not integrated

  std::size_t size() const { return radius.size(); }
};

/// A plane wall; `normal` points into the region the spheres occupy.
struct Wall {
  Vec3 point;
  Vec3 normal;
  Vec3 velocity;
};

/// Periodicity of x and/or y over [lower, lower + length).
struct Periodicity {
  bool periodic[2] = {false, false};
  double lower[2] = {0, 0};
  double length[2] = {0, 0};
};

/// Two spheres i < j, j seen through periodic image (shift_x, shift_y).
struct PairKey {
  std::int32_t i = 0, j = 0;
  std::int16_t shift_x = 0, shift_y = 0;

  friend bool operator<(const PairKey& a, const PairKey& b) {
    if (a.i != b.i) return a.i < b.i;
    if (a.j != b.j) return a.j < b.j;
    if (a.shift_x != b.shift_x) return a.shift_x < b.shift_x;
    return a.shift_y < b.shift_y;
  }
  friend bool operator==(const PairKey& a, const PairKey& b) {
    return a.i == b.i && a.j == b.j && a.shift_x == b.shift_x && a.shift_y == b.shift_y;
  }
};

/// An initial contact with a parallel bond and its linear group (dem-model.md §1.4).
struct Bond {
  PairKey pair;
  BondState state = BondState::kIntact;
  double reference_gap = 0;     ///< gap at bonding: the linear group is force-free there (DESIGN.md §4)
  double stiffness_length = 0;  ///< L of k = E A / L (dem-model.md §1.3), fixed at bonding
  /// Radius a of the contact area A = pi a^2 of k = E A / L, fixed at bonding: min(R1, R2) under the surface-gap
  /// rule (dem-model.md §1.2-§1.3), sqrt(A_neck / pi) under the solid-neck rule; the bond disc is R̄ = λ a.
  double area_radius = 0;
  /// Where the bond acts, when not at the middle of the gap on the line of centres (solid-neck bonds act at
  /// their facet's centroid, NeckBond::centroid): the contact point is c_i + (R_i + g/2 + arm_shift) n +
  /// contact_offset, the offset perpendicular to n and carried with the contact plane like the shear force.
  double arm_shift = 0;
  Vec3 contact_offset;
  Vec3 normal;                  ///< contact normal of the last step (carries the history with the plane)
  LinearSprings linear;         ///< from L, the radii and the masses
  ContactHistory linear_history;
  BondSection section;  ///< from L and the radii
  BondHistory history;
};

/// Where a double field (Column) or three consecutive ones holding a Vec3 (Column3) lie in a BlockTable row.
struct Column {
  int offset;
};
struct Column3 {
  int offset;
};

/// Rows of Width doubles, stored in blocks of kRows rows and field by field inside a block (an array of
/// structures of arrays). The force pass loads one field of a pack of consecutive rows with one aligned vector
/// load, and the whole table streams through the cache as one array: a column per field was two dozen streams,
/// more than the hardware prefetcher follows.
template <int Width>
class BlockTable {
 public:
  static constexpr int kRows = 8;  ///< the widest pack of doubles (AVX-512); narrower packs divide it

  std::size_t size() const { return rows_; }
  /// New rows are zero.
  void resize(std::size_t rows) {
    const std::size_t kept = std::min(rows, blocks_.size() * kRows);
    for (std::size_t row = rows_; row < kept; ++row) clear_row(row);
    blocks_.resize((rows + kRows - 1) / kRows);
    rows_ = rows;
  }
  /// Field c of rows row, row + 1, ... up to the end of row's block, contiguous.
  const double* lanes(std::size_t row, Column c) const { return &blocks_[row / kRows].value[c.offset][row % kRows]; }
  double* lanes(std::size_t row, Column c) { return &blocks_[row / kRows].value[c.offset][row % kRows]; }
  double& operator()(std::size_t row, Column c) { return *lanes(row, c); }
  double operator()(std::size_t row, Column c) const { return *lanes(row, c); }
  /// Asks the cache for row's block (a single stream still outruns the hardware prefetcher).
  void prefetch(std::size_t row) const {
    if (row >= rows_) return;
    for (const auto& field : blocks_[row / kRows].value) __builtin_prefetch(field, 1);
  }
  void copy_row(std::size_t row, const BlockTable& from, std::size_t from_row) {
    for (int f = 0; f < Width; ++f) (*this)(row, Column{f}) = from(from_row, Column{f});
  }
  void clear_row(std::size_t row) {
    for (int f = 0; f < Width; ++f) (*this)(row, Column{f}) = 0.0;
  }
  Vec3 get(std::size_t row, Column3 c) const {
    return {(*this)(row, Column{c.offset}), (*this)(row, Column{c.offset + 1}), (*this)(row, Column{c.offset + 2})};
  }
  void set(std::size_t row, Column3 c, const Vec3& v) {
    (*this)(row, Column{c.offset}) = v.x, (*this)(row, Column{c.offset + 1}) = v.y, (*this)(row, Column{c.offset + 2}) = v.z;
  }

 private:
  struct alignas(64) Block {
    double value[Width][kRows];
  };
  std::vector<Block> blocks_;
  std::size_t rows_ = 0;
};

/// The bonds: keys and states as arrays, the per-bond doubles in a BlockTable, so that the force pass loads a
/// pack of consecutive bonds with one vector load per field. Springs and section are not stored: they follow
/// from the stiffness length, the radii and the masses (DemSystem::bond_record). The column list below and
/// DemSystem::bond_record / set are the one place that lists the fields.
struct BondColumns {
  static constexpr Column reference_gap{0}, stiffness_length{1};
  static constexpr Column3 normal{2};
  static constexpr Column3 linear_shear_force{5};
  static constexpr Column normal_force{8};
  static constexpr Column3 shear_force{9};
  static constexpr Column twist_moment{12};
  static constexpr Column3 bending_moment{13};
  static constexpr Column area_radius{16}, arm_shift{17};
  static constexpr Column3 contact_offset{18};
  static constexpr int kWidth = 21;

  std::vector<PairKey> pair;
  std::vector<BondState> state;
  BlockTable<kWidth> values;

  std::size_t size() const { return pair.size(); }
  void resize(std::size_t n) { pair.resize(n), state.resize(n), values.resize(n); }
  double operator()(std::size_t b, Column c) const { return values(b, c); }
  /// Stores the record's state (its springs and section are derived, not stored).
  void set(std::size_t b, const Bond& bond);
};

/// A contact without a bond (formed during loading), under the engine's contact law (contact_laws.hpp).
struct Contact {
  PairKey pair;
  std::uint8_t active = 0;
  double stiffness_length = 0;  ///< L of k = E A / L, fixed when the contact engages (0 while inactive)
  Vec3 normal;                  ///< contact normal of the last step
  /// What the stable step is estimated with (derived, not state): the law's tangent stiffnesses and dashpots at
  /// the current overlap (a Hertz contact's at least at its stable_step_overlap).
  ContactStiffness stiffness;
  ContactHistory history;
};

/// The unbonded contacts, stored as the bonds are (BondColumns): springs follow from the stiffness length, the
/// radii and the masses (DemSystem::contact_record). The column list below, set and contact_record are the
/// one place that lists the fields.
struct ContactColumns {
  static constexpr Column stiffness_length{0};
  static constexpr Column3 normal{1};
  static constexpr Column3 shear_force{4};
  static constexpr int kWidth = 7;

  std::vector<PairKey> pair;
  std::vector<std::uint8_t> active;
  BlockTable<kWidth> values;

  std::size_t size() const { return pair.size(); }
  void clear() { pair.clear(), active.clear(), values.resize(0); }
  /// Appends contact c of `from` (its whole state), or an inactive contact of `key`.
  void append(const ContactColumns& from, std::size_t c) {
    append(from.pair[c]);
    active.back() = from.active[c];
    values.copy_row(size() - 1, from.values, c);
  }
  void append(const PairKey& key) { pair.push_back(key), active.push_back(0), values.resize(pair.size()); }
  /// Stores the record's state (its springs are derived, not stored).
  void set(std::size_t c, const Contact& contact);
};

struct WallContact {
  std::int32_t wall = 0, particle = 0;
  std::uint8_t active = 0;
  /// Active while the gap is at most this: the contact reference gap, or the smaller gap the sphere had at
  /// the start, so walls placed against the sample carry no force in the reference state (DESIGN.md §4); a
  /// plate face's gap at the start (it presses on the plate from the first step).
  double reference_gap = 0;
  /// a and L of k = E pi a^2 / L: the sphere's radius for both (DESIGN.md §4), or a plate face's area radius
  /// and the centre's distance to the plate.
  double area_radius = 0, stiffness_length = 0;
  /// A plate face is bonded to its plate, as the FEM prescribes u_z on the whole loaded face (DESIGN.md §5):
  /// besides the linear contact (frictionless for roller plates) it carries the normal force and the bending
  /// moment of a parallel bond of its area (DemSystem::tie_section), so that it pulls as well as pushes, resists
  /// tilting and is as stiff as the bonded solid next to it; it slides freely. It acts at the face's centroid on
  /// the plate: contact_offset from the foot of the sphere's centre, in the plane.
  std::uint8_t tied = 0;
  Vec3 contact_offset;
  double tie_normal_force = 0;  ///< the bond part, compression positive
  Vec3 bending_moment;          ///< of the bond part, on the sphere
  ContactHistory history;
};

/// Where and how a bond broke.
struct BondBreak {
  std::int64_t step = 0;
  double time = 0;
  std::int32_t bond = 0;
  BondState mode = BondState::kIntact;
  Vec3 location;
};

/// Force and torque one interaction exerts on its piece 2 in the last step, kept when piece 2 lies too far
/// from piece 1 in the sphere order to receive it directly (force_pass.cpp, deliver_pack).
struct PieceLoad {
  Vec3 force;
  Vec3 torque;
};

/// A sphere's force and torque sums during the force pass, each padded to four doubles so that an interaction's
/// share is added with one vector operation; one cache line per sphere.
struct alignas(64) LoadSum {
  double force[4] = {0, 0, 0, 0}, torque[4] = {0, 0, 0, 0};
};

/// Four doubles of one sphere's state, 32-byte aligned (SphereState).
struct alignas(32) StateRow {
  double v[4] = {0, 0, 0, 0};
};

/// The spheres' state as the force pass gathers it, copied from Particles at its start: position and radius,
/// velocity and mass, angular velocity, one row each, so that a pack of spheres loads whole rows.
struct SphereState {
  std::vector<StateRow> place, motion, spin;

  void resize(std::size_t n) { place.resize(n), motion.resize(n), spin.resize(n); }
  void set(std::size_t k, const Particles& p) {
    place[k] = {{p.position[k].x, p.position[k].y, p.position[k].z, p.radius[k]}};
    motion[k] = {{p.velocity[k].x, p.velocity[k].y, p.velocity[k].z, p.mass[k]}};
    spin[k] = {{p.angular_velocity[k].x, p.angular_velocity[k].y, p.angular_velocity[k].z, 0.0}};
  }
};

struct InteractionCounts {
  std::size_t bonds_intact = 0, bonds_broken = 0, contacts = 0, wall_contacts = 0;
};

/// A renumbering of the spheres that keeps touching spheres close in index: order[k] is the input row of the
/// k-th sphere, sorted by the z, y and x cells of a grid of one largest diameter (input order within a cell).
/// The force pass adds an interaction's shares straight into both spheres only when they are close in index
/// (force_pass.cpp, deliver_pack), so a model in another order (the sphere model lists its spheres by radius) runs
/// slower, not differently. The identity when a sphere is invalid, so that DemSystem names its input row.
std::vector<std::int32_t> spatial_order(const std::vector<Sphere>& spheres);

class DemSystem {
 public:
  /// Spheres with masses from density; throws InputError for invalid parameters.
  DemSystem(const EngineParams& params, const std::vector<Sphere>& spheres, const Periodicity& periodicity = {});

  /// Adds a plane wall; throws InputError if it faces an existing wall it overlaps, or a sphere
  /// centre lies behind it.
  void add_wall(const Wall& wall);
  /// The particle moves with this velocity from now on and is not integrated (platen spheres).
  void prescribe_velocity(std::size_t particle, const Vec3& velocity);
  /// Installs parallel bonds on every pair with surface gap <= bond_gap (DESIGN.md §4), sections pi min(R)^2.
  void bond_initial_contacts();
  /// Installs parallel bonds on the necks of the solid (sphere numbers of this system), each with the neck's
  /// area as its section (meshing/solid_network.hpp), and keeps every other pair within the contact reference
  /// gap at the start out of contact: those spheres share the solid through the spheres between them, and a
  /// contact of theirs would press on an overlap that is no new contact. No periodic axes.
  void bond_necks(const std::vector<NeckBond>& necks);
  /// Sphere `particle` is tied to wall `wall` with contact area `area` centred at `centroid` (a point of the
  /// wall; a plate face of the solid network): the contact is active from the start at its initial gap, and
  /// besides the linear contact (k = E area / L, L the centre's distance to the wall) carries a parallel bond's
  /// normal force and bending moment on that area (WallContact::tied). Before initialize().
  void add_plate_face(std::size_t wall, std::size_t particle, double area, const Vec3& centroid);
  /// Chooses or checks the time step, builds neighbour lists and evaluates the initial forces.
  /// Throws InputError if a requested time step exceeds the stable limit.
  void initialize();

  /// One velocity-Verlet step; throws RunError on a blow-up (non-finite state, runaway motion).
  void step();

  /// Switches the linear dashpots off (Table 1's beta of the parallel bonds' linear group, of the plate ties and of
  /// the linear law's wall contacts; contacts between spheres keep the coefficients they were created with) or
  /// back on. The compression's holds relax to equilibrium without them (CompressionParams::hold_dashpots).
  void set_linear_dashpots(bool on);
  bool linear_dashpots() const { return linear_dashpots_; }
  /// Derives the stable step and the time step again from the present contacts and dashpots (time_step_safety x
  /// the estimate; a given time_step stays as it is).
  void retime();

  /// The stable step of each sphere's translation and rotation at the present contacts (infinite for prescribed
  /// spheres); the stable time step is the least of them.
  void sphere_stable_limits(std::vector<double>& translation_limit, std::vector<double>& rotation_limit) const;

  double time() const { return time_; }
  std::int64_t step_count() const { return step_; }
  double time_step() const { return dt_; }
  double stable_time_step() const { return stable_dt_; }
  /// Smallest stable limit met at any neighbour rebuild so far (contacts formed during loading stiffen the
  /// packing); above time_step() means the step chosen at the start is no longer covered by the estimate.
  double smallest_stable_time_step() const { return smallest_stable_dt_; }
  const EngineParams& params() const { return params_; }
  const Periodicity& periodicity() const { return periodicity_; }

  Particles& particles() { return particles_; }
  const Particles& particles() const { return particles_; }
  std::vector<Wall>& walls() { return walls_; }
  const std::vector<Wall>& walls() const { return walls_; }
  /// The bonds as records, refreshed from the engine's columns when the state has changed since the last
  /// call (not safe to call from two threads at once).
  const std::vector<Bond>& bonds() const;
  /// Bond b as a record, its springs and section derived as the force pass derives them.
  Bond bond_record(std::size_t b) const;
  const std::vector<Contact>& contacts() const;
  /// Contact c as a record, its springs derived as the force pass derives them.
  Contact contact_record(std::size_t c) const;
  const std::vector<WallContact>& wall_contacts() const { return wall_contacts_; }
  const std::vector<BondBreak>& breaks() const { return breaks_; }

  /// Force the spheres exert on wall w (sum over its contacts, fixed order).
  Vec3 wall_force(std::size_t w) const { return wall_forces_[w]; }
  double kinetic_energy() const;
  /// Sets every integrated sphere's velocity and spin to zero (kinetic damping of a relaxation).
  void stop_motion();
  /// Strain energy in all linear springs and bonds.
  double elastic_energy() const;
  InteractionCounts counts() const;
  /// Branch vector from particle i to the image of particle j named by the key.
  Vec3 branch(const PairKey& key) const;
  std::int64_t neighbour_rebuilds() const { return rebuilds_; }

  /// Writes / restores the complete dynamic state; a restored system continues bit for bit.
  void save_checkpoint(std::ostream& out) const;
  void load_checkpoint(std::istream& in);

 private:
  /// Below this many spheres the step runs on one thread: a parallel region costs more than it saves, and on
  /// a loaded machine waiting for a descheduled thread can cost milliseconds.
  static constexpr std::int64_t kParallelThreshold = 4096;

  /// A bond on the pair as it is now (force-free reference state, DESIGN.md §4) with contact area radius a,
  /// acting at `centroid` when given (else at the middle of the gap on the line of centres).
  Bond initial_bond(const PairKey& key, double area_radius, const Vec3* centroid = nullptr) const;
  void install_bonds(const std::vector<Bond>& bonds);
  void raise_inertia_to_arm(std::size_t k, double arm);
  void rebuild_neighbours();
  void collect_pairs(double extra_range, std::vector<PairKey>& out);
  void build_interaction_index();
  /// The forces at the current state, the interactions' history advanced by increment_dt. Within step()
  /// (`within_step`), the drift pass has already refreshed sphere_state_ and zeroed load_sums_, and the force
  /// pass's last sweep over the spheres also applies the step's second half kick; it then returns whether a
  /// velocity became non-finite. Otherwise (initialize()) it refreshes them itself and moves nothing.
  bool compute_forces(double increment_dt, bool within_step);
  /// Start of a force pass for sphere k: its state rows from Particles, its sums zero.
  void begin_sphere_loads(std::size_t k) {
    load_sums_[k] = LoadSum{};
    sphere_state_.set(k, particles_);
  }
  /// Pass-1 force work on the interactions lo .. hi - 1 that fall in the pack starting at `first` (force_pass.cpp).
  template <bool kOffsetContacts>
  void bond_pack(std::int32_t first, std::int32_t lo, std::int32_t hi, double increment_dt,
                 const BondStrength& strength);
  template <class Law>
  void contact_pack(const typename Law::Params& law, std::int32_t first, std::int32_t lo, std::int32_t hi,
                    double increment_dt);
  /// One wall contact's force on its sphere under the law (a plate tie: the bonded linear group and its bond
  /// part), adding it and its torque to the sphere's sums.
  template <class Law>
  Vec3 wall_contact_force(const typename Law::Params& law, WallContact& contact, double increment_dt);
  void prefetch_pieces(const std::vector<PairKey>& pairs, std::size_t first) const;
  double stable_limit() const;
  void scale_masses_to_step_quantile(double quantile);
  double stiffness_length(double radius_i, double radius_j, double distance) const;
  /// The parallel-bond section of a plate tie (WallContact::tied): its area radius and L.
  BondSection tie_section(const WallContact& contact) const {
    return make_bond_section(params_.bond, contact.area_radius, contact.stiffness_length);
  }
  /// The linear group of a plate tie: a bonded contact's springs on the face's area radius and L.
  LinearSprings tie_springs(const WallContact& contact) const {
    return make_linear_springs(params_.bonded_linear, contact.area_radius, contact.stiffness_length,
                               particles_.mass[static_cast<std::size_t>(contact.particle)]);
  }
  double contact_mass(std::size_t i, std::size_t j) const;
  /// The surface gap of a wall contact's sphere to its wall.
  double wall_gap(const WallContact& contact) const;
  /// What a law's springs follow from (ContactShapeT): a sphere pair with its stiffness length, a wall contact.
  ContactShape contact_shape(const PairKey& key, double stiffness_length) const;
  ContactShape wall_shape(const WallContact& contact) const;
  /// The selected law's stiffness and energy of contact c, of wall contact w; and a sphere's stiffness on a
  /// wall at no overlap, the floor of the stable step (stable_limit).
  ContactStiffness contact_stiffness(const Contact& contact, double overlap) const;
  ContactStiffness wall_stiffness(const WallContact& contact, double overlap) const;
  double contact_energy(const ContactShape& shape, double overlap, const ContactHistory& history) const;

  EngineParams params_;
  Periodicity periodicity_;
  Particles particles_;
  std::vector<Wall> walls_;
  std::vector<Vec3> wall_forces_;
  BondColumns bonds_;
  ContactColumns contacts_;
  std::int64_t revision_ = 0;  // changes whenever bonds_ or contacts_ may have
  mutable std::vector<Bond> bond_records_;  // bonds() as of bond_records_revision_
  mutable std::vector<Contact> contact_records_;  // contacts() as of contact_records_revision_
  mutable std::int64_t bond_records_revision_ = -1, contact_records_revision_ = -1;
  std::vector<WallContact> wall_contacts_;
  std::vector<BondBreak> breaks_;
  std::vector<PairKey> excluded_pairs_;   // sorted; never in contact (bond_necks)
  std::vector<WallContact> plate_faces_;  // sorted by (particle, wall); the wall contacts they start as

  // Step-loop buffers, sized at rebuild so the step itself does not allocate.
  // Interactions are stored sorted by their piece 1 (wall contacts by sphere), so the sphere that owns
  // them computes them in order; *_offsets_[k] .. [k+1] is sphere k's range.
  std::vector<std::int32_t> bond_offsets_, contact_offsets_, wall_offsets_;
  // Piece-2 shares not delivered directly (deliver_pack): deferred_slots_[e] is interaction e's slot in
  // deferred_loads_ (bonds, then contacts; -1: delivered directly); sphere k receives the slots
  // deferred_offsets_[k] .. [k + 1], in increasing interaction index.
  std::vector<PieceLoad> deferred_loads_;
  std::vector<std::int32_t> deferred_offsets_;
  std::vector<std::int32_t> deferred_slots_;
  std::vector<Vec3> wall_contact_forces_;     // force on the sphere, per wall contact
  std::vector<LoadSum> load_sums_;            // per sphere, the force pass's sums (Particles::force after it)
  SphereState sphere_state_;                  // per sphere, what the force pass gathers
  std::vector<std::int32_t> fill_;            // scratch of the index build
  struct DofLoad {
    double stiffness = 0, damping = 0;
  };
  mutable std::vector<DofLoad> translation_load_, rotation_load_;  // scratch of stable_limit()
  std::vector<Vec3> reference_positions_;                          // positions at the last rebuild
  std::vector<Vec3> reference_wall_points_;
  std::vector<std::int32_t> broken_this_step_;

  // Rebuild scratch (kept to reuse capacity).
  std::vector<PairKey> candidates_;
  ContactColumns previous_contacts_;
  std::vector<WallContact> previous_wall_contacts_;
  std::vector<std::int32_t> cell_of_, cell_start_, cell_particles_;
  std::vector<Vec3> wrapped_;
  std::vector<std::int32_t> image_x_, image_y_;

  double dt_ = 0, stable_dt_ = 0, smallest_stable_dt_ = 0, time_ = 0, skin_ = 0, max_range_ = 0;
  double min_radius_ = 0;
  std::int64_t step_ = 0, rebuilds_ = 0;
  bool initialized_ = false;
  bool linear_dashpots_ = true;
  /// The damping ratios the dashpots return to (set_linear_dashpots): bonded group normal, shear; linear law normal, shear.
  std::array<double, 4> dashpot_ratios_{};
};

}  // namespace demfem::dem
