// The force pass of DemSystem: every interaction law on SIMD packs of interactions, the deterministic
// delivery of the loads, the wall contacts and the second half kick (DESIGN.md §4).
#include "demfem/dem/system.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
// GCC 12's _mm512_sqrt_pd passes _mm512_undefined_pd() as its merge operand, which -Wuninitialized flags
// at every vector square root (a false positive of GCC 12, located in the intrinsics header).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <experimental/simd>
#if defined(__AVX512F__)
#include <immintrin.h>
#endif
#pragma GCC diagnostic pop
#include <limits>
#include <tuple>

#include "demfem/common/error.hpp"

namespace demfem::dem {
namespace {

/// Contact point and relative motion of two spheres (dem-model.md §1.1, §1.4): the contact point lies
/// in the middle of the gap, lever arms r_1 = a_1 n and r_2 = -a_2 n with a = R + g/2, so the relative
/// contact velocity is v_2 - v_1 - (a_2 omega_2 + a_1 omega_1) x n and the torque of a contact force F
/// is -a (n x F) on either piece. T is double (walls) or a pack of interactions (spheres).
template <class T>
struct PairGeometry {
  ContactMotionT<T> motion;
  T arm_first = 0, arm_second = 0;

  /// n x F for a force F on piece 2: the torques about the centres are -a_1 (n x F) and -a_2 (n x F).
  Vec3T<T> lever(const Vec3T<T>& force) const { return cross(motion.normal, force); }
};

// The force pass runs every sphere-sphere interaction law on a pack of kLanes interactions at once
// (vec3.hpp): packed lanes do the arithmetic of the scalar law, in the same order, so results are
// independent of the pack width and the thread count.
namespace stdx = std::experimental;
using Lane = stdx::native_simd<double>;
using LaneMask = Lane::mask_type;
using LaneVec = Vec3T<Lane>;
constexpr int kLanes = static_cast<int>(Lane::size());

// The pack kernels are flattened so the lanes stay in registers. Under AddressSanitizer every inlined
// temporary keeps a stack slot of its own with red zones, which made one pack's frame 140 kB whose shadow
// is cleared on every call (the sanitized DEM ran 130x slower than Release); there they stay calls.
#if defined(__SANITIZE_ADDRESS__)
#define DEMFEM_PACK_KERNEL
#else
#define DEMFEM_PACK_KERNEL __attribute__((flatten))
#endif

/// Lane t = value(t) for t < kLanes (built in registers, one insert per lane).
template <class Value>
Lane pack(Value value) {
  return Lane([&](auto t) { return value(static_cast<int>(t)); });
}
template <class Value>
LaneMask pack_mask(Value value) {
  return pack([&](int t) { return value(t) ? 1.0 : 0.0; }) != 0.0;
}
/// The lanes of a packed vector, one Vec3 each.
struct Unpacked {
  alignas(stdx::memory_alignment_v<Lane>) double v[3][kLanes];
  explicit Unpacked(const LaneVec& u) {
    u.x.copy_to(v[0], stdx::vector_aligned);
    u.y.copy_to(v[1], stdx::vector_aligned);
    u.z.copy_to(v[2], stdx::vector_aligned);
  }
  Vec3 operator[](int t) const { return {v[0][t], v[1][t], v[2][t]}; }
};

/// The lanes of a packed vector as rows {x, y, z, 0}, so that a lane's share is added to a LoadSum with one
/// vector operation. With AVX-512 the rows come from an in-register transpose instead of scalar moves.
struct LaneRows {
  alignas(32) double row[kLanes][4];
  explicit LaneRows(const LaneVec& v) {
#if defined(__AVX512F__)
    if constexpr (kLanes == 8) {
      const __m512d x = static_cast<__m512d>(v.x), y = static_cast<__m512d>(v.y), z = static_cast<__m512d>(v.z);
      const __m512d zero = _mm512_setzero_pd();
      // 128-bit blocks: xy_even = (x0 y0 | x2 y2 | x4 y4 | x6 y6), z_even = (z0 0 | z2 0 | z4 0 | z6 0), and odd.
      const __m512d xy_even = _mm512_unpacklo_pd(x, y), xy_odd = _mm512_unpackhi_pd(x, y);
      const __m512d z_even = _mm512_unpacklo_pd(z, zero), z_odd = _mm512_unpackhi_pd(z, zero);
      const auto rows_of = [&](const __m512d& xy, const __m512d& z0, int lane) {
        // (xy blocks k, k+1 | z blocks k, k+1), then reordered to rows lane and lane + 2.
        const __m512d low = _mm512_shuffle_f64x2(xy, z0, 0x44), high = _mm512_shuffle_f64x2(xy, z0, 0xEE);
        const __m512d low_rows = _mm512_shuffle_f64x2(low, low, 0xD8);
        const __m512d high_rows = _mm512_shuffle_f64x2(high, high, 0xD8);
        _mm256_store_pd(row[lane], _mm512_castpd512_pd256(low_rows));
        _mm256_store_pd(row[lane + 2], _mm512_extractf64x4_pd(low_rows, 1));
        _mm256_store_pd(row[lane + 4], _mm512_castpd512_pd256(high_rows));
        _mm256_store_pd(row[lane + 6], _mm512_extractf64x4_pd(high_rows, 1));
      };
      rows_of(xy_even, z_even, 0);
      rows_of(xy_odd, z_odd, 1);
      return;
    }
#endif
    const Unpacked u(v);
    for (int t = 0; t < kLanes; ++t)
      row[t][0] = u.v[0][t], row[t][1] = u.v[1][t], row[t][2] = u.v[2][t], row[t][3] = 0.0;
  }
};

/// Four doubles of a 32-byte aligned row (LaneRows, LoadSum) as one 256-bit value, and a per-element mask.
using RowVector = double __attribute__((vector_size(32), aligned(32), may_alias));
using RowMask = long long __attribute__((vector_size(32)));
inline RowVector load_row(const double* row) { return *reinterpret_cast<const RowVector*>(row); }
inline void store_row(double* out, const RowVector& v) { *reinterpret_cast<RowVector*>(out) = v; }
/// sum += row, component by component.
inline void add_row(double* sum, const double* row) { store_row(sum, load_row(sum) + load_row(row)); }

/// Per-lane element offsets for a gather.
struct LaneOffsets {
  alignas(64) std::int32_t v[kLanes];
};

/// Rows rows[offsets[t]] of a SphereState table, transposed: lane t of xyz and of w is that row's (v0, v1, v2) and
/// v3. With AVX-512 eight 32-byte row loads and a register transpose replace 32 per-lane inserts (hardware
/// gathers, AVX-512 and AVX2, measured no faster than the inserts).
struct GatheredRows {
  LaneVec xyz;
  Lane w;
};
GatheredRows gather_rows(const std::vector<StateRow>& rows, const LaneOffsets& offsets) {
  GatheredRows g;
#if defined(__AVX512F__)
  if constexpr (kLanes == 8) {
    const auto two_rows = [&](int a, int b) {
      return _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_load_pd(rows[offsets.v[a]].v)),
                                _mm256_load_pd(rows[offsets.v[b]].v), 1);
    };
    const __m512d r04 = two_rows(0, 4), r15 = two_rows(1, 5), r26 = two_rows(2, 6), r37 = two_rows(3, 7);
    // (x0 x1 z0 z1 x4 x5 z4 z5), (y0 y1 w0 w1 y4 y5 w4 w5), and the same of rows 2, 3, 6, 7.
    const __m512d xz01 = _mm512_unpacklo_pd(r04, r15), yw01 = _mm512_unpackhi_pd(r04, r15);
    const __m512d xz23 = _mm512_unpacklo_pd(r26, r37), yw23 = _mm512_unpackhi_pd(r26, r37);
    const __m512i first = _mm512_setr_epi64(0, 1, 8, 9, 4, 5, 12, 13);
    const __m512i second = _mm512_setr_epi64(2, 3, 10, 11, 6, 7, 14, 15);
    g.xyz.x = Lane(_mm512_permutex2var_pd(xz01, first, xz23));
    g.xyz.y = Lane(_mm512_permutex2var_pd(yw01, first, yw23));
    g.xyz.z = Lane(_mm512_permutex2var_pd(xz01, second, xz23));
    g.w = Lane(_mm512_permutex2var_pd(yw01, second, yw23));
    return g;
  }
#endif
  g.xyz = {pack([&](int t) { return rows[offsets.v[t]].v[0]; }), pack([&](int t) { return rows[offsets.v[t]].v[1]; }),
           pack([&](int t) { return rows[offsets.v[t]].v[2]; })};
  g.w = pack([&](int t) { return rows[offsets.v[t]].v[3]; });
  return g;
}

/// The interactions of one pack: lanes begin .. end - 1 hold interactions first + t, the interactions
/// lo .. hi - 1 of the pass that fall in the pack first .. first + kLanes - 1 (first a multiple of kLanes, so a
/// pack never straddles two BlockTable blocks). Tables are loaded and stored only in those lanes; gathers
/// through index[t] repeat the nearest of them in the other lanes (their results are computed and dropped).
struct PackIndex {
  std::int32_t first = 0;
  int begin = 0, end = 0;
  LaneMask active;
  LaneOffsets rows;  ///< first + t clamped to the lanes held

  PackIndex(std::int32_t first_interaction, std::int32_t lo, std::int32_t hi)
      : first(first_interaction),
        begin(static_cast<int>(std::max(lo - first_interaction, 0))),
        end(static_cast<int>(std::min(hi - first_interaction, kLanes))),
        active([&] {
          Lane lane([](auto t) { return static_cast<double>(t); });
          return lane >= static_cast<double>(begin) && lane < static_cast<double>(end);
        }()) {
    for (int t = 0; t < kLanes; ++t) rows.v[t] = first + std::clamp(t, begin, end - 1);
  }
  std::int32_t operator[](int t) const { return rows.v[t]; }

  template <int Width>
  Lane load(const BlockTable<Width>& table, Column c) const {
    Lane v = 0.0;
    where(active, v).copy_from(table.lanes(first, c), stdx::vector_aligned);
    return v;
  }
  template <int Width>
  LaneVec load(const BlockTable<Width>& table, Column3 c) const {
    return {load(table, Column{c.offset}), load(table, Column{c.offset + 1}), load(table, Column{c.offset + 2})};
  }
  /// Stores the lanes held that are set in `mask`.
  template <int Width>
  void store(const Lane& v, BlockTable<Width>& table, Column c, const LaneMask& mask) const {
    where(active && mask, v).copy_to(table.lanes(first, c), stdx::vector_aligned);
  }
  template <int Width>
  void store(const LaneVec& v, BlockTable<Width>& table, Column3 c, const LaneMask& mask) const {
    store(v.x, table, Column{c.offset}, mask), store(v.y, table, Column{c.offset + 1}, mask);
    store(v.z, table, Column{c.offset + 2}, mask);
  }
  template <int Width, class Field>
  void store(const Lane& v, BlockTable<Width>& table, Field c) const {
    store(v, table, c, active);
  }
  template <int Width, class Field>
  void store(const LaneVec& v, BlockTable<Width>& table, Field c) const {
    store(v, table, c, active);
  }
};

/// How far ahead of its pack the force pass asks for table rows.
constexpr std::size_t kPrefetchRows = 128;
/// How many interactions ahead of its pack the force pass asks for the sums and state rows of the piece-2
/// spheres (32 and 64 measured alike on the FCC peer scene, 16 and 128 slower).
constexpr std::size_t kPieceLookahead = 64;

/// Runs pack(first) for the packs that hold the interactions lo .. hi - 1, aligned to kLanes.
template <class Pack>
void for_each_pack(std::int32_t lo, std::int32_t hi, Pack pack) {
  for (std::int32_t first = lo - lo % kLanes; first < hi; first += kLanes) pack(first);
}

/// Packed geometry of sphere pairs with their branch vectors, from the spheres' packed state.
struct PackedPair {
  LaneOffsets first, second;  ///< the spheres i and j of each lane
  LaneVec branch;
  Lane distance2, distance, gap;
  Lane radius_first, radius_second;

  template <class KeyOf>
  PackedPair(const SphereState& state, const Periodicity& periodicity, const PackIndex& index, KeyOf key_of) {
    bool shifted = false;
    for (int t = 0; t < kLanes; ++t) {
      const PairKey& key = key_of(index[t]);
      first.v[t] = key.i, second.v[t] = key.j;
      shifted |= key.shift_x != 0 || key.shift_y != 0;
    }
    const GatheredRows place_first = gather_rows(state.place, first), place_second = gather_rows(state.place, second);
    // The branch vector as DemSystem::branch computes it: x_j - x_i, then the periodic image shift (most packs
    // have none).
    branch = place_second.xyz - place_first.xyz;
    if (shifted) {
      branch.x += pack([&](int t) { return key_of(index[t]).shift_x * periodicity.length[0]; });
      branch.y += pack([&](int t) { return key_of(index[t]).shift_y * periodicity.length[1]; });
    }
    radius_first = place_first.w;
    radius_second = place_second.w;
    distance2 = norm2(branch);
    distance = lane_sqrt(distance2);
    gap = distance - radius_first - radius_second;
  }

  Lane min_radius() const { return lane_min(radius_first, radius_second); }
  /// R* = R_i R_j / (R_i + R_j) of Hertz's contact (hertz_mindlin.hpp).
  Lane effective_radius() const { return radius_first * radius_second / (radius_first + radius_second); }

  /// The contact geometry and relative motion (PairGeometry) against the previous normals, and the reduced mass
  /// m_i m_j / (m_i + m_j) as DemSystem::contact_mass computes it. The contact point lies at the middle of the
  /// gap on the line of centres, or (kOffsetContacts) arm_shift further along it and `offset` off it (Bond).
  template <bool kOffsetContacts = false>
  PairGeometry<Lane> geometry(const SphereState& state, const LaneVec& previous_normal, double dt, Lane& contact_mass,
                              const Lane& arm_shift = Lane(0.0), const LaneVec& offset = {}) const {
    const LaneVec normal = branch * (1.0 / distance);
    Lane arm_first = radius_first + 0.5 * gap, arm_second = radius_second + 0.5 * gap;
    if constexpr (kOffsetContacts) arm_first += arm_shift, arm_second -= arm_shift;
    const GatheredRows motion_first = gather_rows(state.motion, first);
    const GatheredRows motion_second = gather_rows(state.motion, second);
    const LaneVec &vi = motion_first.xyz, &vj = motion_second.xyz;
    const LaneVec wi = gather_rows(state.spin, first).xyz, wj = gather_rows(state.spin, second).xyz;
    LaneVec velocity = vj - vi - cross(arm_second * wj + arm_first * wi, normal);
    if constexpr (kOffsetContacts) velocity += cross(wj - wi, offset);  // omega x (x_c - c) of the offset part
    contact_mass = motion_first.w * motion_second.w / (motion_first.w + motion_second.w);
    // Built in place: a copy of the packed motion (a kilobyte) cost a memcpy call per pack.
    return {ContactMotionT<Lane>::from(normal, previous_normal, gap, velocity, wj - wi, 0.5 * dot(wi + wj, normal), dt),
            arm_first, arm_second};
  }
};

// Fixed chunks of consecutive spheres, the same for every thread count: an interaction adds its shares
// straight into both spheres when piece 2 lies in piece 1's chunk or the next one (almost always, the sphere
// models and lattices being numbered locally), and leaves piece 2's share as a deferred load otherwise. The
// force pass runs the even chunks, then the odd ones, so no two threads ever add into the same sphere.
constexpr int kChunkShift = 12;  // 4096 spheres
inline std::int32_t chunk_of(std::int32_t sphere) { return sphere >> kChunkShift; }
/// Whether piece 2 (sphere `second`) takes its share straight from the interaction owned by sphere `first`.
inline bool delivered_directly(std::int32_t first, std::int32_t second) {
  return chunk_of(second) - chunk_of(first) <= 1;
}

/// Adds both pieces' shares of every delivered lane (index.begin <= t < index.end) to the spheres' sums, in lane
/// order: piece 2 gets `force` and `second_torque`, piece 1 -force and `first_torque`. Piece 2's share of a pair
/// not delivered directly is left in deferred[slots[interaction]] instead.
void deliver_pack(LoadSum* sums, PieceLoad* deferred, const std::int32_t* slots, const PackIndex& index,
                  const PackedPair& pair, const LaneMask& delivered, const LaneVec& force, const LaneVec& first_torque,
                  const LaneVec& second_torque) {
  const LaneRows force_rows(force), first_torque_rows(first_torque), second_torque_rows(second_torque);
  // Piece 1's sums stay in registers while consecutive lanes share their sphere, as a sphere's interactions do,
  // so that a lane's add does not wait for the store and reload of the lane before. The sphere's sums are
  // still stored at every lane, so a later piece-2 add to it in this pack reads them up to date. The register
  // is chosen by a blend and the reload, when not needed, reads a zero row: a branch here mispredicts.
  alignas(32) static constexpr double kZeroRow[4] = {0, 0, 0, 0};
  RowVector force_sum{}, torque_sum{};
  std::int32_t running = -1;
  for (int t = index.begin; t < index.end; ++t) {
    if (!delivered[t]) continue;
    const std::int32_t i = pair.first.v[t], j = pair.second.v[t];
    const double* f = force_rows.row[t];
    const double* m = second_torque_rows.row[t];
    const bool same = i == running;
    const RowMask keep = RowMask{} - static_cast<long long>(same);
    force_sum = keep ? force_sum : load_row(same ? kZeroRow : sums[i].force);
    torque_sum = keep ? torque_sum : load_row(same ? kZeroRow : sums[i].torque);
    force_sum -= load_row(f);  // exactly adding -force
    torque_sum += load_row(first_torque_rows.row[t]);
    store_row(sums[i].force, force_sum);
    store_row(sums[i].torque, torque_sum);
    running = i;
    if (delivered_directly(i, j)) {
      add_row(sums[j].force, f);
      add_row(sums[j].torque, m);
    } else {
      deferred[slots[index[t]]] = {{f[0], f[1], f[2]}, {m[0], m[1], m[2]}};
    }
  }
}

/// Sphere (piece 2) against wall (piece 1). The contact point lies at the middle of the gap below the centre,
/// or for a plate tie on the wall at its face's centroid (WallContact::tied).
inline PairGeometry<double> wall_geometry(const Particles& p, const Wall& wall, const WallContact& contact, double dt) {
  PairGeometry<double> g;
  const std::size_t k = static_cast<std::size_t>(contact.particle);
  const double gap = dot(p.position[k] - wall.point, wall.normal) - p.radius[k];
  g.arm_second = p.radius[k] + (contact.tied ? gap : 0.5 * gap);
  const Vec3& w = p.angular_velocity[k];
  Vec3 velocity = p.velocity[k] - wall.velocity - cross(g.arm_second * w, wall.normal);
  if (contact.tied) velocity += cross(w, contact.contact_offset);
  g.motion = ContactMotion::from(wall.normal, wall.normal, gap, velocity, w, 0.5 * dot(w, wall.normal), dt);
  return g;
}

/// Cundall's local damping on one body (dem-model.md §1.6): F_d = -alpha |F| sign(v) per component.
void apply_local_damping(double alpha, const Vec3& velocity, Vec3& load) {
  for (int a = 0; a < 3; ++a)
    if (velocity[a] != 0.0) load[a] -= alpha * std::abs(load[a]) * (velocity[a] > 0.0 ? 1.0 : -1.0);
}
}  // namespace

// Ranges of each sphere's own interactions (it is piece 1), and the slots of the deferred loads each sphere
// receives as piece 2, consecutive and in increasing interaction index: every force sum then runs in an order
// that does not depend on the thread count (DESIGN.md §4 determinism; compute_forces).
void DemSystem::build_interaction_index() {
  const std::size_t n = particles_.size();
  const std::size_t nb = bonds_.size(), nc = contacts_.size();
  if (nb + nc > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
    throw RunError("too many interactions for 32-bit indices");
  // offsets[k] .. offsets[k + 1]: the entries e < count with owner(e) == k (owner -1: none).
  const auto ranges = [n](std::vector<std::int32_t>& offsets, std::size_t count, auto owner) {
    offsets.assign(n + 1, 0);
    for (std::size_t e = 0; e < count; ++e)
      if (const std::int32_t k = owner(e); k >= 0) ++offsets[k + 1];
    for (std::size_t k = 0; k < n; ++k) offsets[k + 1] += offsets[k];
  };
  ranges(bond_offsets_, nb, [&](std::size_t e) { return bonds_.pair[e].i; });
  ranges(contact_offsets_, nc, [&](std::size_t e) { return contacts_.pair[e].i; });
  ranges(wall_offsets_, wall_contacts_.size(), [&](std::size_t e) { return wall_contacts_[e].particle; });
  // Interaction e (bonds, then contacts) defers its piece-2 share to sphere j, or delivers it directly (-1).
  const auto deferred_to = [&](std::size_t e) {
    const PairKey& key = e < nb ? bonds_.pair[e] : contacts_.pair[e - nb];
    return delivered_directly(key.i, key.j) ? -1 : key.j;
  };
  ranges(deferred_offsets_, nb + nc, deferred_to);
  deferred_slots_.assign(nb + nc, -1);
  fill_.assign(deferred_offsets_.begin(), deferred_offsets_.end() - 1);
  for (std::size_t e = 0; e < nb + nc; ++e)
    if (const std::int32_t k = deferred_to(e); k >= 0) deferred_slots_[e] = fill_[k]++;
  deferred_loads_.assign(static_cast<std::size_t>(deferred_offsets_[n]), PieceLoad{});
  wall_contact_forces_.assign(wall_contacts_.size(), Vec3{});
}

// Asks the cache for the sums and state rows of the piece-2 spheres of interactions first .. first + kLanes - 1.
// A sphere is first touched as piece 2 of a sphere about one layer below it, long after the drift pass wrote
// its rows; without this the pass waits on those misses (the FCC peer scene ran about 19 % slower).
void DemSystem::prefetch_pieces(const std::vector<PairKey>& pairs, std::size_t first) const {
  const std::size_t end = std::min(first + kLanes, pairs.size());
  for (std::size_t e = first; e < end; ++e) {
    const std::int32_t j = pairs[e].j;
    __builtin_prefetch(&load_sums_[j], 1);
    __builtin_prefetch(&sphere_state_.place[j]);
    __builtin_prefetch(&sphere_state_.motion[j]);
    __builtin_prefetch(&sphere_state_.spin[j]);
  }
}

// One pack of bonds (parallel bond plus its linear group, dem-model.md §1.4-§1.5), delivered in bond order.
template <bool kOffsetContacts>
DEMFEM_PACK_KERNEL void DemSystem::bond_pack(std::int32_t first, std::int32_t lo, std::int32_t hi,
                                                   double increment_dt, const BondStrength& strength) {
  const PackIndex index(first, lo, hi);
  BondColumns& bonds = bonds_;
  BlockTable<BondColumns::kWidth>& values = bonds.values;
  values.prefetch(static_cast<std::size_t>(first) + kPrefetchRows);
  const auto key_of = [&](std::int32_t b) -> const PairKey& { return bonds.pair[b]; };
  const PackedPair pair(sphere_state_, periodicity_, index, key_of);
  prefetch_pieces(bonds.pair, static_cast<std::size_t>(first) + kPieceLookahead);
  Lane contact_mass;
  LaneVec offset;
  PairGeometry<Lane> g;
  if constexpr (kOffsetContacts) {
    offset = index.load(values, bonds.contact_offset);
    g = pair.geometry<true>(sphere_state_, index.load(values, bonds.normal), increment_dt, contact_mass,
                            index.load(values, bonds.arm_shift), offset);
  } else {
    g = pair.geometry(sphere_state_, index.load(values, bonds.normal), increment_dt, contact_mass);
  }

  // Springs and section from L, the radii and the masses, exactly as bond_record derives them.
  const Lane length = index.load(values, bonds.stiffness_length), area_radius = index.load(values, bonds.area_radius);
  const BondSectionT<Lane> section = make_bond_section(params_.bond, area_radius, length);
  BondHistoryT<Lane> history;
  history.normal_force = index.load(values, bonds.normal_force);
  history.shear_force = index.load(values, bonds.shear_force);
  history.twist_moment = index.load(values, bonds.twist_moment);
  history.bending_moment = index.load(values, bonds.bending_moment);
  const LaneMask intact = pack_mask([&](int t) { return bonds.state[index[t]] == BondState::kIntact; });

  const BondLoadT<Lane> bl = parallel_bond_step(section, history, g.motion);
  const auto failure = parallel_bond_failure(strength, section, history);
  // A bond that fails takes its force and moment with it (dem-model.md §1.5); a broken one keeps zeros.
  const LaneMask holds = intact && !failure.tension && !failure.shear;

  const LinearSpringsT<Lane> springs =
      make_linear_springs(params_.bonded_linear, area_radius, length, contact_mass);
  ContactHistoryT<Lane> linear_history{index.load(values, bonds.linear_shear_force)};
  const Lane overlap = index.load(values, bonds.reference_gap) - g.motion.gap;
  const LaneMask touching = overlap >= 0.0;
  const LaneVec linear = linear_contact_step(params_.bonded_linear, springs, overlap, linear_history, g.motion);
  // Apart from the reference gap the linear group carries no spring force; its dashpots act while bonded.
  const LaneVec dashpot = select(holds, linear_dashpot_force(springs, g.motion), LaneVec{});
  const LaneVec force = select(holds, bl.force, LaneVec{}) + select(touching, linear, dashpot);
  const LaneVec moment = select(holds, bl.moment, LaneVec{});
  const LaneVec lever = g.lever(force);
  // The offset part of the contact point's arm adds e x F on piece 2 and takes it from piece 1.
  LaneVec offset_torque;
  if constexpr (kOffsetContacts) {
    offset_torque = cross(offset, force);
    index.store(carry_into_contact_plane(offset, g.motion), values, bonds.contact_offset);
  }

  index.store(g.motion.normal, values, bonds.normal);
  index.store(select(touching, linear_history.shear_force, LaneVec{}), values, bonds.linear_shear_force);
  index.store(select(holds, history.normal_force, Lane(0.0)), values, bonds.normal_force);
  index.store(select(holds, history.shear_force, LaneVec{}), values, bonds.shear_force);
  index.store(select(holds, history.twist_moment, Lane(0.0)), values, bonds.twist_moment);
  index.store(select(holds, history.bending_moment, LaneVec{}), values, bonds.bending_moment);
  const LaneMask breaking = intact && !holds;
  if (any_of(breaking))
    for (int t = index.begin; t < index.end; ++t)
      if (breaking[t]) {
        bonds.state[index[t]] = failure.tension[t] ? BondState::kBrokenTension : BondState::kBrokenShear;
#pragma omp critical(dem_bond_breaks)
        broken_this_step_.push_back(index[t]);
      }
  deliver_pack(load_sums_.data(), deferred_loads_.data(), deferred_slots_.data(), index, pair, index.active, force,
               -(g.arm_first * lever + moment + offset_torque), moment - g.arm_second * lever + offset_torque);
}

// One pack of unbonded sphere-sphere contacts under the contact law (contact_law.hpp; dem-model.md §1.1,
// §1.3-§1.4). A contact is engaged below the reference gap; it gets its stiffness length when it engages and
// loses it (and its history) when it separates, which happens in scalar code since it is rare.
template <class Law>
DEMFEM_PACK_KERNEL void DemSystem::contact_pack(const typename Law::Params& law, std::int32_t first,
                                                      std::int32_t lo, std::int32_t hi, double increment_dt) {
  const PackIndex index(first, lo, hi);
  ContactColumns& contacts = contacts_;
  BlockTable<ContactColumns::kWidth>& values = contacts.values;
  values.prefetch(static_cast<std::size_t>(first) + kPrefetchRows);
  const std::size_t nb = bonds_.size();
  const double contact_gap = params_.contact_reference_gap;
  const auto key_of = [&](std::int32_t c) -> const PairKey& { return contacts.pair[c]; };
  const PackedPair pair(sphere_state_, periodicity_, index, key_of);
  prefetch_pieces(contacts.pair, static_cast<std::size_t>(first) + kPieceLookahead);
  const Lane reach = pair.radius_first + pair.radius_second + contact_gap;
  const Lane overlap = contact_gap - pair.gap;
  // Most list entries are near misses: their geometry is never needed.
  const LaneMask engaged = pair.distance2 <= reach * reach && overlap >= 0.0;
  bool any = false;
  for (int t = index.begin; t < index.end; ++t) {
    const std::int32_t c = index[t];
    if (!engaged[t]) {
      if (contacts.active[c]) contacts.active[c] = 0, values.clear_row(c);
      if (!delivered_directly(pair.first.v[t], pair.second.v[t]))
        deferred_loads_[deferred_slots_[nb + c]] = PieceLoad{};
      continue;
    }
    any = true;
    if (!contacts.active[c]) {  // a new contact below the reference gap (dem-model.md §1.1)
      const double ri = pair.radius_first[t], rj = pair.radius_second[t];
      contacts.active[c] = 1;  // its history is zero, so the turn from the unset normal carries nothing
      values(c, contacts.stiffness_length) = stiffness_length(ri, rj, ri + rj + pair.gap[t]);
    }
  }
  if (!any) return;
  ContactShapeT<Lane> shape;
  const PairGeometry<Lane> g =
      pair.geometry(sphere_state_, index.load(values, contacts.normal), increment_dt, shape.contact_mass);
  // Springs from the shape, exactly as contact_record derives them (a unit length in the lanes not engaged
  // keeps their dropped arithmetic finite).
  shape.area_radius = pair.min_radius();
  shape.stiffness_length = select(engaged, index.load(values, contacts.stiffness_length), Lane(1.0));
  shape.effective_radius = pair.effective_radius();
  ContactHistoryT<Lane> history{index.load(values, contacts.shear_force)};
  const LaneVec force = Law::step(law, Law::springs(law, shape), overlap, history, g.motion);
  const LaneVec lever = g.lever(force);
  index.store(g.motion.normal, values, contacts.normal, engaged);
  index.store(history.shear_force, values, contacts.shear_force, engaged);
  deliver_pack(load_sums_.data(), deferred_loads_.data(), deferred_slots_.data() + nb, index, pair, engaged, force,
               -(g.arm_first * lever), -(g.arm_second * lever));
}

// Inlined into the force pass's sweep, as the wall contacts were before the contact laws became a concept: the
// engine contracts multiply-adds into FMA (dem/CMakeLists.txt), where they contract depends on the code the
// compiler sees at once, and the linear law keeps the bits it had.
template <class Law>
__attribute__((always_inline)) inline Vec3 DemSystem::wall_contact_force(const typename Law::Params& law, WallContact& wc, double increment_dt) {
  const Particles& p = particles_;
  const PairGeometry<double> g = wall_geometry(p, walls_[wc.wall], wc, increment_dt);
  const double overlap = wc.reference_gap - g.motion.gap;
  if (overlap < 0.0 && !wc.tied) {
    if (wc.active) wc = WallContact{wc.wall, wc.particle, 0, wc.reference_gap, wc.area_radius, wc.stiffness_length, 0, {}, 0, {}, {}};
    return {};
  }
  wc.active = 1;
  Vec3 f, torque;
  if (!wc.tied) {
    f = Law::step(law, Law::springs(law, wall_shape(wc)), overlap, wc.history, g.motion);
  } else {
    // A plate tie is a bonded contact whatever the contact law: the linear group of the parallel-bond model,
    // its Coulomb limit the linear wall's (frictionless roller plates), and the bond part, accumulated
    // incrementally as a parallel bond's normal force and bending moment (P&C04, dem-model.md §1.4), with the
    // arm of the face's centroid off the centre line.
    f = linear_contact_step(params_.contact.of<LinearContactLaw>(), tie_springs(wc), overlap, wc.history, g.motion);
    const BondSection tie = tie_section(wc);
    wc.tie_normal_force -= tie.normal_stiffness() * g.motion.normal_increment();
    wc.bending_moment -= tie.bending_stiffness() * g.motion.bending_increment();
    f += wc.tie_normal_force * g.motion.normal;
    torque = cross(wc.contact_offset, f) + wc.bending_moment;
  }
  torque -= g.arm_second * g.lever(f);
  LoadSum& sum = load_sums_[wc.particle];
  for (int a = 0; a < 3; ++a) sum.force[a] += f[a], sum.torque[a] += torque[a];
  return f;
}

bool DemSystem::compute_forces(double increment_dt, bool within_step) {
  Particles& p = particles_;
  const auto n_i = static_cast<std::int64_t>(p.size());
  const double alpha = params_.local_damping;
  const BondStrength strength(params_.bond);
  broken_this_step_.clear();
  ++revision_;

  // The interactions owned (as piece 1) by spheres begin .. end - 1: bonds, then contacts, then walls, each in
  // index order and in packs across sphere boundaries, adding both pieces' shares as deliver_pack does.
  const auto owned_interactions = [&](std::int64_t begin, std::int64_t end) {
    const std::int32_t bonds_lo = bond_offsets_[begin], bonds_hi = bond_offsets_[end];
    // Bonds on the solid's necks act at their facets' centroids; the paper's bonds on the line of centres.
    if (params_.bond_rule == BondRule::kSolidNeck) {
      for_each_pack(bonds_lo, bonds_hi, [&](std::int32_t first) {
        bond_pack<true>(first, bonds_lo, bonds_hi, increment_dt, strength);
      });
    } else {
      for_each_pack(bonds_lo, bonds_hi, [&](std::int32_t first) {
        bond_pack<false>(first, bonds_lo, bonds_hi, increment_dt, strength);
      });
    }
    params_.contact.visit([&](auto law, const auto& law_params) {
      using Law = decltype(law);
      const std::int32_t contacts_lo = contact_offsets_[begin], contacts_hi = contact_offsets_[end];
      for_each_pack(contacts_lo, contacts_hi, [&](std::int32_t first) {
        contact_pack<Law>(law_params, first, contacts_lo, contacts_hi, increment_dt);
      });
      for (std::int32_t w = wall_offsets_[begin]; w < wall_offsets_[end]; ++w)
        wall_contact_forces_[w] = wall_contact_force<Law>(law_params, wall_contacts_[w], increment_dt);
    });
  };
  const std::int64_t chunks = (n_i + (std::int64_t{1} << kChunkShift) - 1) >> kChunkShift;

  const double half_kick = within_step ? 0.5 * dt_ : 0.0;
  int non_finite = 0;
#pragma omp parallel if (n_i >= kParallelThreshold)
  {
    if (!within_step) {
#pragma omp for schedule(static)
      for (std::int64_t k = 0; k < n_i; ++k) begin_sphere_loads(static_cast<std::size_t>(k));
    }
    // Pass 1, the even chunks and then the odd ones: a chunk adds into its own spheres and the next chunk's,
    // so the chunks of one wave never share a sphere. Each sphere's sum therefore runs in a fixed order, the
    // same for every thread count: the interactions of the earlier of its own chunk and the chunk before it
    // (bonds, contacts, walls, each in index order), then those of the other, then its deferred loads.
    for (std::int64_t wave = 0; wave < 2; ++wave) {
#pragma omp for schedule(dynamic, 1)
      for (std::int64_t c = wave; c < chunks; c += 2)
        owned_interactions(c << kChunkShift, std::min(n_i, (c + 1) << kChunkShift));
    }
    // Pass 2: each sphere adds its deferred loads, in increasing interaction index (its slots, consecutive),
    // and within a step takes the second half kick of velocity Verlet (one sweep over the spheres, not two).
#pragma omp for schedule(static) reduction(| : non_finite)
    for (std::int64_t k = 0; k < n_i; ++k) {
      const LoadSum& sum = load_sums_[k];
      Vec3 f{sum.force[0], sum.force[1], sum.force[2]}, t{sum.torque[0], sum.torque[1], sum.torque[2]};
      for (std::int32_t e = deferred_offsets_[k]; e < deferred_offsets_[k + 1]; ++e) {
        const PieceLoad& load = deferred_loads_[e];
        f += load.force;
        t += load.torque;
      }
      if (alpha > 0.0 && !p.prescribed[k]) {
        apply_local_damping(alpha, p.velocity[k], f);
        apply_local_damping(alpha, p.angular_velocity[k], t);
      }
      p.force[k] = f;
      p.torque[k] = t;
      if (within_step && !p.prescribed[k]) {
        p.velocity[k] += (half_kick * p.inv_mass[k]) * f;
        p.angular_velocity[k] += (half_kick * p.inv_inertia[k]) * t;
        non_finite |= !std::isfinite(norm2(p.velocity[k]) + norm2(p.angular_velocity[k]));
      }
    }
  }

  for (Vec3& f : wall_forces_) f = {};
  for (std::size_t w = 0; w < wall_contacts_.size(); ++w)
    wall_forces_[wall_contacts_[w].wall] -= wall_contact_forces_[w];

  if (!broken_this_step_.empty()) {
    std::sort(broken_this_step_.begin(), broken_this_step_.end());
    for (std::int32_t b : broken_this_step_) {
      const PairKey& pair = bonds_.pair[b];
      const Vec3 d = branch(pair);
      const double distance = norm(d);
      const double gap = distance - p.radius[pair.i] - p.radius[pair.j];
      const Vec3 location = p.position[pair.i] + ((p.radius[pair.i] + 0.5 * gap) / distance) * d;
      breaks_.push_back({step_, time_, b, bonds_.state[b], location});
    }
  }
  return non_finite != 0;
}

}  // namespace demfem::dem
