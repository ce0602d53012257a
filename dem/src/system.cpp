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
#include <istream>
#include <limits>
#include <ostream>
#include <tuple>

#include "binary_io.hpp"
#include "demfem/common/error.hpp"

namespace demfem::dem {
namespace {

/// Below this many spheres the step runs on one thread: a parallel region costs more than it saves, and on
/// a loaded machine waiting for a descheduled thread can cost milliseconds.
constexpr std::int64_t kParallelThreshold = 4096;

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

constexpr char kCheckpointMagic[8] = {'D', 'E', 'M', 'F', 'E', 'M', 'C', '3'};

using binary::read_value;
using binary::read_vector;
using binary::write_value;
using binary::write_vector;

}  // namespace

std::vector<std::int32_t> spatial_order(const std::vector<Sphere>& spheres) {
  std::vector<std::int32_t> order(spheres.size());
  for (std::size_t k = 0; k < spheres.size(); ++k) order[k] = static_cast<std::int32_t>(k);
  const auto valid = [](const Sphere& s) {
    return std::isfinite(s.x) && std::isfinite(s.y) && std::isfinite(s.z) && std::isfinite(s.r) && s.r > 0;
  };
  if (spheres.empty() || !std::all_of(spheres.begin(), spheres.end(), valid)) return order;
  Vec3 lower{spheres[0].x, spheres[0].y, spheres[0].z};
  double largest = 0;
  for (const Sphere& s : spheres) {
    lower = {std::min(lower.x, s.x), std::min(lower.y, s.y), std::min(lower.z, s.z)};
    largest = std::max(largest, s.r);
  }
  const double cell = 2.0 * largest;
  const auto c = [&](double x, double low) { return static_cast<std::int64_t>(std::floor((x - low) / cell)); };
  std::vector<std::tuple<std::int64_t, std::int64_t, std::int64_t, std::int32_t>> keys;
  keys.reserve(spheres.size());
  for (std::size_t k = 0; k < spheres.size(); ++k) {
    const Sphere& s = spheres[k];
    keys.emplace_back(c(s.z, lower.z), c(s.y, lower.y), c(s.x, lower.x), static_cast<std::int32_t>(k));
  }
  std::sort(keys.begin(), keys.end());
  for (std::size_t k = 0; k < keys.size(); ++k) order[k] = std::get<3>(keys[k]);
  return order;
}

DemSystem::DemSystem(const EngineParams& params, const std::vector<Sphere>& spheres, const Periodicity& periodicity)
    : params_(params), periodicity_(periodicity) {
  params_.validate();
  if (spheres.empty()) throw InputError("the sphere model holds no spheres");
  if (spheres.size() > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max() / 4))
    throw InputError("too many spheres for 32-bit indices");
  for (int a = 0; a < 2; ++a)
    if (periodicity_.periodic[a]) {
      require_finite("periodic lower bound", periodicity_.lower[a]);
      require_positive("periodic length", periodicity_.length[a]);
    }
  const std::size_t n = spheres.size();
  Particles& p = particles_;
  p.position.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const Sphere& s = spheres[k];
    for (double v : {s.x, s.y, s.z})
      if (!std::isfinite(v)) throw InputError(fmt::format("sphere {} has a non-finite coordinate", k));
    if (!(s.r > 0) || !std::isfinite(s.r))
      throw InputError(fmt::format("sphere {} has radius {}, not positive", k, s.r));
    p.position[k] = {s.x, s.y, s.z};
    p.radius.push_back(s.r);
    const double mass_radius = std::max(s.r, params_.min_mass_radius);  // density scaling (parameters.hpp)
    const double mass = params_.mass_scale * params_.density * 4.0 / 3.0 * kPi * mass_radius * mass_radius * mass_radius;
    p.mass.push_back(mass);
    p.inertia.push_back(0.4 * mass * mass_radius * mass_radius);
    p.inv_mass.push_back(1.0 / mass);
    p.inv_inertia.push_back(1.0 / p.inertia.back());
  }
  p.initial_position = p.position;
  p.velocity.assign(n, Vec3{});
  p.angular_velocity.assign(n, Vec3{});
  p.rotation.assign(n, Vec3{});
  p.force.assign(n, Vec3{});
  p.torque.assign(n, Vec3{});
  load_sums_.resize(n);
  sphere_state_.resize(n);
  p.prescribed.assign(n, 0);
  min_radius_ = *std::min_element(p.radius.begin(), p.radius.end());
  double mean_radius = 0;
  for (double r : p.radius) mean_radius += r;
  mean_radius /= static_cast<double>(n);
  skin_ = params_.skin > 0 ? params_.skin : 0.2 * mean_radius;
  max_range_ = params_.contact_reference_gap;
}

void DemSystem::add_wall(const Wall& wall) {
  if (initialized_) throw InputError("walls must be added before the system is initialised");
  for (double v : {wall.point.x, wall.point.y, wall.point.z, wall.normal.x, wall.normal.y, wall.normal.z,
                   wall.velocity.x, wall.velocity.y, wall.velocity.z})
    require_finite("wall coordinate", v);
  const double length = norm(wall.normal);
  if (!(length > 0)) throw InputError("wall normal must not be zero");
  Wall w = wall;
  w.normal = wall.normal * (1.0 / length);
  for (const Wall& other : walls_)
    if (dot(other.normal, w.normal) < -0.999999 && !(dot(w.point - other.point, other.normal) > 0.0))
      throw InputError(fmt::format("walls overlap: the wall through ({}, {}, {}) lies behind the opposite wall",
                                   w.point.x, w.point.y, w.point.z));
  for (std::size_t k = 0; k < particles_.size(); ++k)
    if (!(dot(particles_.position[k] - w.point, w.normal) > 0.0))
      throw InputError(fmt::format("sphere {} has its centre behind the wall through ({}, {}, {})", k, w.point.x,
                                   w.point.y, w.point.z));
  walls_.push_back(w);
  wall_forces_.push_back({});
}

void DemSystem::prescribe_velocity(std::size_t particle, const Vec3& velocity) {
  particles_.prescribed.at(particle) = 1;
  particles_.velocity[particle] = velocity;
  particles_.angular_velocity[particle] = {};
}

void BondColumns::set(std::size_t b, const Bond& bond) {
  pair[b] = bond.pair;
  state[b] = bond.state;
  values(b, reference_gap) = bond.reference_gap;
  values(b, stiffness_length) = bond.stiffness_length;
  values(b, area_radius) = bond.area_radius;
  values(b, arm_shift) = bond.arm_shift;
  values.set(b, contact_offset, bond.contact_offset);
  values.set(b, normal, bond.normal);
  values.set(b, linear_shear_force, bond.linear_history.shear_force);
  values(b, normal_force) = bond.history.normal_force, values(b, twist_moment) = bond.history.twist_moment;
  values.set(b, shear_force, bond.history.shear_force);
  values.set(b, bending_moment, bond.history.bending_moment);
}

Bond DemSystem::bond_record(std::size_t b) const {
  const BlockTable<BondColumns::kWidth>& v = bonds_.values;
  Bond bond;
  bond.pair = bonds_.pair[b];
  bond.state = bonds_.state[b];
  bond.reference_gap = v(b, BondColumns::reference_gap);
  bond.stiffness_length = v(b, BondColumns::stiffness_length);
  bond.area_radius = v(b, BondColumns::area_radius);
  bond.arm_shift = v(b, BondColumns::arm_shift);
  bond.contact_offset = v.get(b, BondColumns::contact_offset);
  bond.normal = v.get(b, BondColumns::normal);
  bond.linear = make_linear_springs(params_.bonded_linear, bond.area_radius, bond.stiffness_length,
                                    contact_mass(bond.pair.i, bond.pair.j));
  bond.linear_history.shear_force = v.get(b, BondColumns::linear_shear_force);
  bond.section = make_bond_section(params_.bond, bond.area_radius, bond.stiffness_length);
  bond.history = {v(b, BondColumns::normal_force), v.get(b, BondColumns::shear_force),
                  v(b, BondColumns::twist_moment), v.get(b, BondColumns::bending_moment)};
  return bond;
}

void ContactColumns::set(std::size_t c, const Contact& contact) {
  pair[c] = contact.pair;
  active[c] = contact.active;
  values(c, stiffness_length) = contact.stiffness_length;
  values.set(c, normal, contact.normal);
  values.set(c, shear_force, contact.history.shear_force);
}

Contact DemSystem::contact_record(std::size_t c) const {
  const BlockTable<ContactColumns::kWidth>& v = contacts_.values;
  Contact contact;
  contact.pair = contacts_.pair[c];
  contact.active = contacts_.active[c];
  contact.stiffness_length = v(c, ContactColumns::stiffness_length);
  contact.normal = v.get(c, ContactColumns::normal);
  if (contact.active) {
    const PairKey& key = contact.pair;
    contact.springs = make_linear_springs(params_.contact, std::min(particles_.radius[key.i], particles_.radius[key.j]),
                                          contact.stiffness_length, contact_mass(key.i, key.j));
  }
  contact.history.shear_force = v.get(c, ContactColumns::shear_force);
  return contact;
}

/// Records rebuilt from the engine's columns when `revision` has moved since they were made.
template <class Record, class MakeRecord>
const std::vector<Record>& refresh_records(std::vector<Record>& records, std::int64_t& made_at, std::int64_t revision,
                                           std::size_t count, MakeRecord make) {
  if (made_at != revision) {
    records.resize(count);
    for (std::size_t k = 0; k < count; ++k) records[k] = make(k);
    made_at = revision;
  }
  return records;
}

const std::vector<Bond>& DemSystem::bonds() const {
  return refresh_records(bond_records_, bond_records_revision_, revision_, bonds_.size(),
                         [this](std::size_t b) { return bond_record(b); });
}

const std::vector<Contact>& DemSystem::contacts() const {
  return refresh_records(contact_records_, contact_records_revision_, revision_, contacts_.size(),
                         [this](std::size_t c) { return contact_record(c); });
}

Vec3 DemSystem::branch(const PairKey& key) const {
  Vec3 d = particles_.position[key.j] - particles_.position[key.i];
  d.x += key.shift_x * periodicity_.length[0];
  d.y += key.shift_y * periodicity_.length[1];
  return d;
}

double DemSystem::stiffness_length(double radius_i, double radius_j, double distance) const {
  return params_.stiffness_length == StiffnessLength::kRadiusSum ? radius_i + radius_j : distance;
}

double DemSystem::contact_mass(std::size_t i, std::size_t j) const {
  const double mi = particles_.mass[i], mj = particles_.mass[j];
  return mi * mj / (mi + mj);
}

// Cell list: cells at least one interaction range wide, so every pair within range lies in the 27
// cells around a sphere; periodic axes wrap with an image shift (the pair key stores it relative to
// the unwrapped positions, so it stays valid while spheres cross the boundary).
void DemSystem::collect_pairs(double extra_range, std::vector<PairKey>& out) {
  const Particles& p = particles_;
  const std::size_t n = p.size();
  const double max_radius = *std::max_element(p.radius.begin(), p.radius.end());
  const double range = 2.0 * max_radius + extra_range;

  wrapped_ = p.position;
  image_x_.assign(n, 0);
  image_y_.assign(n, 0);
  for (int a = 0; a < 2; ++a) {
    if (!periodicity_.periodic[a]) continue;
    std::vector<std::int32_t>& image = a == 0 ? image_x_ : image_y_;
    for (std::size_t k = 0; k < n; ++k) {
      const double shift = std::floor((wrapped_[k][a] - periodicity_.lower[a]) / periodicity_.length[a]);
      image[k] = static_cast<std::int32_t>(shift);
      wrapped_[k][a] -= shift * periodicity_.length[a];
    }
  }
  std::int64_t cells[3];
  double lower[3], width[3];
  for (int a = 0; a < 3; ++a) {
    if (a < 2 && periodicity_.periodic[a]) {
      cells[a] = static_cast<std::int64_t>(std::floor(periodicity_.length[a] / range));
      if (cells[a] < 3)
        throw InputError(fmt::format("periodic length {} along {} is shorter than three interaction ranges ({})",
                                     periodicity_.length[a], a == 0 ? 'x' : 'y', 3 * range));
      lower[a] = periodicity_.lower[a];
      width[a] = periodicity_.length[a] / static_cast<double>(cells[a]);
    } else {
      double lo = wrapped_[0][a], hi = lo;
      for (const Vec3& x : wrapped_) lo = std::min(lo, x[a]), hi = std::max(hi, x[a]);
      cells[a] = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::floor((hi - lo) / range)));
      lower[a] = lo;
      width[a] = cells[a] > 1 ? (hi - lo) / static_cast<double>(cells[a]) : std::max(range, hi - lo + range);
    }
  }
  // Sparse scenes: coarsen non-periodic axes so the grid has at most ~2 cells per sphere.
  const auto total_cells = [&] { return cells[0] * cells[1] * cells[2]; };
  while (total_cells() > 2 * static_cast<std::int64_t>(n) + 64) {
    int widest = -1;
    for (int a = 0; a < 3; ++a)
      if (!(a < 2 && periodicity_.periodic[a]) && cells[a] > 1 && (widest < 0 || cells[a] > cells[widest])) widest = a;
    if (widest < 0) break;
    const double extent = width[widest] * static_cast<double>(cells[widest]);
    cells[widest] = (cells[widest] + 1) / 2;
    width[widest] = extent / static_cast<double>(cells[widest]);
  }
  const auto cell_coordinate = [&](double x, int a) {
    const auto c = static_cast<std::int64_t>(std::floor((x - lower[a]) / width[a]));
    return std::clamp<std::int64_t>(c, 0, cells[a] - 1);
  };
  const std::int64_t ncells = total_cells();
  cell_of_.resize(n);
  cell_start_.assign(static_cast<std::size_t>(ncells) + 1, 0);
  for (std::size_t k = 0; k < n; ++k) {
    const std::int64_t c =
        cell_coordinate(wrapped_[k].x, 0) +
        cells[0] * (cell_coordinate(wrapped_[k].y, 1) + cells[1] * cell_coordinate(wrapped_[k].z, 2));
    cell_of_[k] = static_cast<std::int32_t>(c);
    ++cell_start_[static_cast<std::size_t>(c) + 1];
  }
  for (std::int64_t c = 0; c < ncells; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_particles_.resize(n);
  fill_.assign(cell_start_.begin(), cell_start_.end() - 1);
  for (std::size_t k = 0; k < n; ++k) cell_particles_[fill_[cell_of_[k]]++] = static_cast<std::int32_t>(k);

  out.clear();
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t first = out.size();
    const std::int64_t c = cell_of_[i];
    const std::int64_t home[3] = {c % cells[0], (c / cells[0]) % cells[1], c / (cells[0] * cells[1])};
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int offset[3] = {dx, dy, dz};
          std::int64_t neighbour[3];
          int shift[2] = {0, 0};
          bool inside = true;
          for (int a = 0; a < 3; ++a) {
            std::int64_t q = home[a] + offset[a];
            if (a < 2 && periodicity_.periodic[a]) {
              if (q < 0) q += cells[a], shift[a] = -1;
              if (q >= cells[a]) q -= cells[a], shift[a] = 1;
            } else if (q < 0 || q >= cells[a]) {
              inside = false;
            }
            neighbour[a] = q;
          }
          if (!inside) continue;
          const std::int64_t nc = neighbour[0] + cells[0] * (neighbour[1] + cells[1] * neighbour[2]);
          for (std::int32_t s = cell_start_[nc]; s < cell_start_[nc + 1]; ++s) {
            const std::int32_t j = cell_particles_[s];
            if (static_cast<std::size_t>(j) <= i) continue;
            Vec3 d = wrapped_[j] - wrapped_[i];
            d.x += shift[0] * periodicity_.length[0];
            d.y += shift[1] * periodicity_.length[1];
            const double reach = p.radius[i] + p.radius[j] + extra_range;
            const double d2 = norm2(d);
            if (d2 >= reach * reach) continue;
            if (d2 == 0.0) throw InputError(fmt::format("spheres {} and {} have the same centre", i, j));
            PairKey key;
            key.i = static_cast<std::int32_t>(i);
            key.j = j;
            key.shift_x = static_cast<std::int16_t>(shift[0] - image_x_[j] + image_x_[i]);
            key.shift_y = static_cast<std::int16_t>(shift[1] - image_y_[j] + image_y_[i]);
            out.push_back(key);
          }
        }
    std::sort(out.begin() + static_cast<std::ptrdiff_t>(first), out.end());
  }
}

Bond DemSystem::initial_bond(const PairKey& key, double area_radius, const Vec3* centroid) const {
  const double distance = norm(branch(key));
  if (!(distance > 0)) throw InputError(fmt::format("spheres {} and {} have the same centre", key.i, key.j));
  const double ri = particles_.radius[key.i], rj = particles_.radius[key.j];
  Bond b;
  b.pair = key;
  b.reference_gap = distance - ri - rj;
  b.stiffness_length = stiffness_length(ri, rj, distance);
  b.area_radius = area_radius;
  b.normal = branch(key) * (1.0 / distance);
  if (centroid) {
    const Vec3 arm = *centroid - particles_.position[key.i];
    const double along = dot(arm, b.normal);
    b.arm_shift = along - (ri + 0.5 * b.reference_gap);
    b.contact_offset = arm - along * b.normal;
  }
  return b;
}

void DemSystem::install_bonds(const std::vector<Bond>& bonds) {
  if (initialized_) throw InputError("bonds must be installed before the system is initialised");
  bonds_.resize(bonds.size());
  for (std::size_t b = 0; b < bonds.size(); ++b) bonds_.set(b, bonds[b]);
  ++revision_;
}

void DemSystem::bond_initial_contacts() {
  std::vector<PairKey> pairs;
  collect_pairs(params_.bond_gap, pairs);
  std::vector<Bond> bonds;
  for (const PairKey& key : pairs) {
    const double ri = particles_.radius[key.i], rj = particles_.radius[key.j];
    if (norm(branch(key)) - ri - rj > params_.bond_gap) continue;
    bonds.push_back(initial_bond(key, std::min(ri, rj)));
  }
  install_bonds(bonds);
}

void DemSystem::bond_necks(const std::vector<NeckBond>& necks) {
  if (periodicity_.periodic[0] || periodicity_.periodic[1])
    throw InputError("bonds from the solid's necks need a non-periodic sample (lateral_boundary free or walls)");
  std::vector<Bond> bonds;
  for (const NeckBond& neck : necks) {
    const auto n = static_cast<std::int32_t>(particles_.size());
    if (neck.i < 0 || neck.j < 0 || neck.i >= n || neck.j >= n || neck.i == neck.j || !(neck.area > 0))
      throw InputError(fmt::format("neck ({}, {}) with area {} does not join two spheres of the {}", neck.i, neck.j, neck.area, n));
    PairKey key;
    key.i = std::min(neck.i, neck.j);
    key.j = std::max(neck.i, neck.j);
    const Vec3 centroid{neck.centroid[0], neck.centroid[1], neck.centroid[2]};
    bonds.push_back(initial_bond(key, std::sqrt(neck.area / kPi), &centroid));
  }
  std::sort(bonds.begin(), bonds.end(), [](const Bond& a, const Bond& b) { return a.pair < b.pair; });
  for (const Bond& b : bonds) {
    const double gap = b.reference_gap;
    const double along_i = particles_.radius[b.pair.i] + 0.5 * gap + b.arm_shift;
    const double along_j = particles_.radius[b.pair.j] + 0.5 * gap - b.arm_shift;
    raise_inertia_to_arm(static_cast<std::size_t>(b.pair.i), std::sqrt(along_i * along_i + norm2(b.contact_offset)));
    raise_inertia_to_arm(static_cast<std::size_t>(b.pair.j), std::sqrt(along_j * along_j + norm2(b.contact_offset)));
  }
  for (std::size_t b = 1; b < bonds.size(); ++b)
    if (bonds[b].pair == bonds[b - 1].pair)
      throw InputError(fmt::format("neck ({}, {}) is listed twice", bonds[b].pair.i, bonds[b].pair.j));
  install_bonds(bonds);
  std::vector<PairKey> near;
  collect_pairs(params_.contact_reference_gap, near);
  excluded_pairs_.clear();
  std::size_t b = 0;
  for (const PairKey& key : near) {
    if (norm(branch(key)) - particles_.radius[key.i] - particles_.radius[key.j] > params_.contact_reference_gap) continue;
    while (b < bonds.size() && bonds[b].pair < key) ++b;
    if (b < bonds.size() && bonds[b].pair == key) continue;
    excluded_pairs_.push_back(key);
  }
}

// A sphere of a solid-neck model stands for its part of the solid, which reaches out to its facets: its moment
// of inertia is at least that of a sphere of its mass reaching its farthest contact point, 0.4 m a^2. The
// contacts' forces turn it with levers up to that arm, so with the sphere's own 0.4 m r^2 the rotational
// stable step would be several times the translational one's smaller; the equilibrium the quasi-static loading
// follows does not depend on inertia (as density scaling, EngineParams::min_mass_radius).
void DemSystem::raise_inertia_to_arm(std::size_t k, double arm) {
  Particles& p = particles_;
  const double inertia = 0.4 * p.mass[k] * arm * arm;
  if (!(inertia > p.inertia[k])) return;
  p.inertia[k] = inertia;
  p.inv_inertia[k] = 1.0 / inertia;
}

void DemSystem::add_plate_face(std::size_t wall, std::size_t particle, double area, const Vec3& centroid) {
  if (initialized_) throw InputError("plate faces must be added before the system is initialised");
  if (wall >= walls_.size() || particle >= particles_.size() || !(area > 0) || !std::isfinite(area))
    throw InputError(fmt::format("plate face of sphere {} on wall {} with area {}: no such sphere or wall, or no area",
                                 particle, wall, area));
  const Wall& w = walls_[wall];
  WallContact face;
  face.wall = static_cast<std::int32_t>(wall);
  face.particle = static_cast<std::int32_t>(particle);
  face.stiffness_length = dot(particles_.position[particle] - w.point, w.normal);
  face.reference_gap = face.stiffness_length - particles_.radius[particle];
  face.area_radius = std::sqrt(area / kPi);
  face.tied = 1;
  const Vec3 foot = particles_.position[particle] - face.stiffness_length * w.normal;
  face.contact_offset = centroid - foot;
  face.contact_offset -= dot(face.contact_offset, w.normal) * w.normal;
  raise_inertia_to_arm(particle, std::sqrt(face.stiffness_length * face.stiffness_length + norm2(face.contact_offset)));
  const auto before = [](const WallContact& a, const WallContact& b) {
    return a.particle < b.particle || (a.particle == b.particle && a.wall < b.wall);
  };
  const auto at = std::lower_bound(plate_faces_.begin(), plate_faces_.end(), face, before);
  if (at != plate_faces_.end() && !before(face, *at))
    throw InputError(fmt::format("sphere {} has two plate faces on wall {}", particle, wall));
  plate_faces_.insert(at, face);
}

void DemSystem::rebuild_neighbours() {
  collect_pairs(max_range_ + skin_, candidates_);
  std::swap(previous_contacts_, contacts_);
  contacts_.clear();
  std::size_t b = 0, c = 0, x = 0;
  for (const PairKey& key : candidates_) {
    while (b < bonds_.size() && bonds_.pair[b] < key) ++b;
    if (b < bonds_.size() && bonds_.pair[b] == key) continue;  // bonded pairs live in bonds_
    while (x < excluded_pairs_.size() && excluded_pairs_[x] < key) ++x;
    if (x < excluded_pairs_.size() && excluded_pairs_[x] == key) continue;
    while (c < previous_contacts_.size() && previous_contacts_.pair[c] < key) ++c;
    if (c < previous_contacts_.size() && previous_contacts_.pair[c] == key) {
      contacts_.append(previous_contacts_, c);
    } else {
      contacts_.append(key);
    }
  }
  previous_wall_contacts_.swap(wall_contacts_);
  wall_contacts_.clear();
  std::size_t w_prev = 0, face = 0;
  for (std::size_t k = 0; k < particles_.size(); ++k)
    for (std::size_t w = 0; w < walls_.size(); ++w) {
      WallContact key;
      key.wall = static_cast<std::int32_t>(w);
      key.particle = static_cast<std::int32_t>(k);
      const auto before = [&](const WallContact& wc) {
        return wc.particle < key.particle || (wc.particle == key.particle && wc.wall < key.wall);
      };
      while (face < plate_faces_.size() && before(plate_faces_[face])) ++face;
      const bool plate_face = face < plate_faces_.size() && !before(plate_faces_[face]) &&
                              plate_faces_[face].particle == key.particle && plate_faces_[face].wall == key.wall;
      const double gap = dot(particles_.position[k] - walls_[w].point, walls_[w].normal) - particles_.radius[k];
      if (plate_face) {
        key = plate_faces_[face];  // always listed: it presses on the plate from its initial gap
      } else {
        if (gap >= max_range_ + skin_) continue;
        key.reference_gap = initialized_ ? max_range_ : std::min(max_range_, gap);
        key.area_radius = key.stiffness_length = particles_.radius[k];
      }
      while (w_prev < previous_wall_contacts_.size() && before(previous_wall_contacts_[w_prev])) ++w_prev;
      const bool carried = w_prev < previous_wall_contacts_.size() &&
                           previous_wall_contacts_[w_prev].wall == key.wall &&
                           previous_wall_contacts_[w_prev].particle == key.particle;
      wall_contacts_.push_back(carried ? previous_wall_contacts_[w_prev] : key);
    }
  ++revision_;
  build_interaction_index();
  if (initialized_) smallest_stable_dt_ = std::min(smallest_stable_dt_, stable_limit());
  reference_positions_ = particles_.position;
  reference_wall_points_.clear();
  for (const Wall& w : walls_) reference_wall_points_.push_back(w.point);
  ++rebuilds_;
}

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
__attribute__((flatten)) void DemSystem::bond_pack(std::int32_t first, std::int32_t lo, std::int32_t hi,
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
  LinearHistoryT<Lane> linear_history{index.load(values, bonds.linear_shear_force)};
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

// One pack of unbonded sphere-sphere contacts (linear model, dem-model.md §1.1, §1.3-§1.4). A contact is
// engaged below the reference gap; it gets its springs when it engages and loses them (and its history)
// when it separates, which happens in scalar code since it is rare.
__attribute__((flatten)) void DemSystem::contact_pack(std::int32_t first, std::int32_t lo, std::int32_t hi,
                                                      double increment_dt) {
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
    if (!contacts.active[c]) {  // a new linear contact below the reference gap (dem-model.md §1.1)
      const double ri = pair.radius_first[t], rj = pair.radius_second[t];
      contacts.active[c] = 1;  // its history is zero, so the turn from the unset normal carries nothing
      values(c, contacts.stiffness_length) = stiffness_length(ri, rj, ri + rj + pair.gap[t]);
    }
  }
  if (!any) return;
  Lane contact_mass;
  const PairGeometry<Lane> g =
      pair.geometry(sphere_state_, index.load(values, contacts.normal), increment_dt, contact_mass);
  // Springs from L, the radii and the masses, exactly as contact_record derives them (a unit length in the
  // lanes not engaged keeps their dropped arithmetic finite).
  const Lane length = select(engaged, index.load(values, contacts.stiffness_length), Lane(1.0));
  const LinearSpringsT<Lane> springs =
      make_linear_springs(params_.contact, pair.min_radius(), length, contact_mass);
  LinearHistoryT<Lane> history{index.load(values, contacts.shear_force)};
  const LaneVec force = linear_contact_step(params_.contact, springs, overlap, history, g.motion);
  const LaneVec lever = g.lever(force);
  index.store(g.motion.normal, values, contacts.normal, engaged);
  index.store(history.shear_force, values, contacts.shear_force, engaged);
  deliver_pack(load_sums_.data(), deferred_loads_.data(), deferred_slots_.data() + nb, index, pair, engaged, force,
               -(g.arm_first * lever), -(g.arm_second * lever));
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
    const std::int32_t contacts_lo = contact_offsets_[begin], contacts_hi = contact_offsets_[end];
    for_each_pack(contacts_lo, contacts_hi, [&](std::int32_t first) {
      contact_pack(first, contacts_lo, contacts_hi, increment_dt);
    });
    for (std::int32_t w = wall_offsets_[begin]; w < wall_offsets_[end]; ++w) {
      WallContact& wc = wall_contacts_[w];
      const PairGeometry<double> g = wall_geometry(p, walls_[wc.wall], wc, increment_dt);
      const double overlap = wc.reference_gap - g.motion.gap;
      Vec3 f;
      if (overlap >= 0.0 || wc.tied) {
        if (!wc.active) {  // sphere-wall: a = L = R or a plate face's, reduced mass = the sphere's (DESIGN.md §4)
          // A plate tie's springs are a bonded contact's (the linear group of the parallel-bond model); its
          // Coulomb limit stays the wall's (frictionless roller plates).
          wc.springs = make_linear_springs(wc.tied ? params_.bonded_linear : params_.contact, wc.area_radius,
                                           wc.stiffness_length, p.mass[wc.particle]);
          wc.active = 1;
        }
        f = linear_contact_step(params_.contact, wc.springs, overlap, wc.history, g.motion);
        Vec3 torque;
        if (wc.tied) {
          // The tie's bond part, accumulated incrementally as a parallel bond's normal force and bending moment
          // (P&C04, dem-model.md §1.4), and the arm of the face's centroid off the centre line.
          const BondSection tie = tie_section(wc);
          wc.tie_normal_force -= tie.normal_stiffness() * g.motion.normal_increment();
          wc.bending_moment -= tie.bending_stiffness() * g.motion.bending_increment();
          f += wc.tie_normal_force * g.motion.normal;
          torque = cross(wc.contact_offset, f) + wc.bending_moment;
        }
        torque -= g.arm_second * g.lever(f);
        LoadSum& sum = load_sums_[wc.particle];
        for (int a = 0; a < 3; ++a) sum.force[a] += f[a], sum.torque[a] += torque[a];
      } else if (wc.active) {
        wc = WallContact{wc.wall, wc.particle, 0, wc.reference_gap, wc.area_radius, wc.stiffness_length, 0, {}, 0, {}, {}, {}};
      }
      wall_contact_forces_[w] = f;
    }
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

// Stable step of the central-difference scheme per body and degree of freedom (dem-model.md §1.7):
// f * sqrt(M / K), with K the summed stiffness acting on the body (translation: N/m, rotation: N m/rad
// including tangential springs x lever arm^2), and f = sqrt(1 + zeta^2) - zeta the viscous correction for
// that degree of freedom's own damping ratio zeta = C / (2 sqrt(M K)), C the summed dashpots. Using the
// per-body ratio rather than the contact's beta matters for rotation: the tangential dashpots act on
// I = 0.4 m R^2 through R^2 and make rotation far more damped (and the explicit step shorter) than
// translation. K includes at least one wall contact per sphere, so an isolated sphere is covered too.
double DemSystem::stable_limit() const {
  const Particles& p = particles_;
  const std::size_t n = p.size();
  using Dof = DofLoad;
  std::vector<Dof>& translation = translation_load_;
  std::vector<Dof>& rotation = rotation_load_;
  translation.assign(n, Dof{});
  rotation.assign(n, Dof{});
  // arm2: the squared distance from the centre to the contact point. On the line of centres only the shear
  // springs turn the sphere; off it (off_line) the normal ones do too.
  const auto add = [&](std::size_t k, const LinearSprings& s, double bond_kt, double bond_kr, double arm2, bool off_line) {
    translation[k].stiffness += std::max(s.kn, s.ks) + bond_kt;
    translation[k].damping += std::max(s.cn, s.cs);
    rotation[k].stiffness += ((off_line ? std::max(s.kn, s.ks) : s.ks) + bond_kt) * arm2 + bond_kr;
    rotation[k].damping += (off_line ? std::max(s.cn, s.cs) : s.cs) * arm2;
  };
  const auto radius2 = [&](std::size_t k) { return p.radius[k] * p.radius[k]; };
  for (std::size_t k = 0; k < bonds_.size(); ++k) {
    const Bond b = bond_record(k);
    const bool intact = b.state == BondState::kIntact;
    const double kt = intact ? std::max(b.section.normal_stiffness(), b.section.shear_stiffness()) : 0.0;
    const double kr = intact ? std::max(b.section.bending_stiffness(), b.section.twist_stiffness()) : 0.0;
    // A bond off the line of centres (Bond::contact_offset) turns its spheres with the offset as lever too.
    const double gap = norm(branch(b.pair)) - p.radius[b.pair.i] - p.radius[b.pair.j];
    const double along_i = p.radius[b.pair.i] + 0.5 * gap + b.arm_shift, along_j = p.radius[b.pair.j] + 0.5 * gap - b.arm_shift;
    const double offset2 = norm2(b.contact_offset);
    const bool off_line = offset2 > 0.0;
    add(b.pair.i, b.linear, kt, kr, off_line ? std::max(radius2(b.pair.i), along_i * along_i + offset2) : radius2(b.pair.i), off_line);
    add(b.pair.j, b.linear, kt, kr, off_line ? std::max(radius2(b.pair.j), along_j * along_j + offset2) : radius2(b.pair.j), off_line);
  }
  for (std::size_t k = 0; k < contacts_.size(); ++k) {
    if (!contacts_.active[k]) continue;
    const Contact c = contact_record(k);
    add(c.pair.i, c.springs, 0, 0, radius2(c.pair.i), false), add(c.pair.j, c.springs, 0, 0, radius2(c.pair.j), false);
  }
  for (const WallContact& c : wall_contacts_) {
    if (!c.active) continue;
    if (!c.tied) {
      add(c.particle, c.springs, 0, 0, radius2(c.particle), false);
      continue;
    }
    const BondSection tie = tie_section(c);
    add(c.particle, c.springs, tie.normal_stiffness(), tie.bending_stiffness(),
        c.stiffness_length * c.stiffness_length + norm2(c.contact_offset), true);
  }
  const auto limit_of = [](double inertia, const Dof& dof) {
    const double zeta = dof.damping / (2.0 * std::sqrt(inertia * dof.stiffness));
    return (std::sqrt(1.0 + zeta * zeta) - zeta) * std::sqrt(inertia / dof.stiffness);
  };
  double limit = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < n; ++k) {
    if (p.prescribed[k]) continue;
    const LinearSprings wall = make_linear_springs(params_.contact, p.radius[k], p.radius[k], p.mass[k]);
    const double arm2 = p.radius[k] * p.radius[k];
    const Dof t = translation[k].stiffness > std::max(wall.kn, wall.ks)
                      ? translation[k]
                      : Dof{std::max(wall.kn, wall.ks), std::max(wall.cn, wall.cs)};
    const Dof r = rotation[k].stiffness > wall.ks * arm2 ? rotation[k] : Dof{wall.ks * arm2, wall.cs * arm2};
    limit = std::min({limit, limit_of(p.mass[k], t), limit_of(p.inertia[k], r)});
  }
  return limit;
}

void DemSystem::initialize() {
  rebuild_neighbours();
  compute_forces(0.0, false);
  stable_dt_ = smallest_stable_dt_ = stable_limit();
  if (!std::isfinite(stable_dt_) && params_.time_step == 0.0)
    throw InputError("every sphere moves prescribed: give time_step, there is no stable limit to derive it from");
  if (params_.time_step > 0.0) {
    if (params_.time_step > stable_dt_)
      throw InputError(
          fmt::format("time_step {:.6g} exceeds the stable limit {:.6g} (stiffest contact, lightest sphere, "
                      "damping correction)",
                      params_.time_step, stable_dt_));
    dt_ = params_.time_step;
  } else {
    dt_ = params_.time_step_safety * stable_dt_;
  }
  initialized_ = true;
}

void DemSystem::step() {
  if (!initialized_) throw InputError("DemSystem::step called before initialize");
  Particles& p = particles_;
  const double dt = dt_, half = 0.5 * dt_;
  const auto n_i = static_cast<std::int64_t>(p.size());
  double max_shift2 = 0.0, max_move2 = 0.0;
  int non_finite = 0;
#pragma omp parallel for schedule(static) reduction(max                      \
                                                    : max_shift2, max_move2) \
    reduction(|                                                              \
              : non_finite) if (n_i >= kParallelThreshold)
  for (std::int64_t k = 0; k < n_i; ++k) {
    if (!p.prescribed[k]) {
      p.velocity[k] += (half * p.inv_mass[k]) * p.force[k];
      p.angular_velocity[k] += (half * p.inv_inertia[k]) * p.torque[k];
      p.rotation[k] += dt * p.angular_velocity[k];
    }
    const Vec3 move = dt * p.velocity[k];
    p.position[k] += move;
    const double move2 = norm2(move);
    const double shift2 = norm2(p.position[k] - reference_positions_[k]);
    non_finite |= !std::isfinite(move2 + shift2);
    max_move2 = std::max(max_move2, move2);
    max_shift2 = std::max(max_shift2, shift2);
    begin_sphere_loads(static_cast<std::size_t>(k));  // the force pass below reads the drifted state
  }
  if (non_finite) throw RunError(fmt::format("blow-up at step {}: a sphere reached a non-finite state", step_ + 1));
  const double blowup_move = 0.5 * min_radius_;
  if (max_move2 > blowup_move * blowup_move)
    throw RunError(
        fmt::format("blow-up at step {} (t = {:.6g}): a sphere moved {:.3g} in one step, more than half the "
                    "smallest radius; check the parameters or reduce time_step",
                    step_ + 1, time_, std::sqrt(max_move2)));
  double max_wall_shift = 0.0;
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    walls_[w].point += dt * walls_[w].velocity;
    max_wall_shift = std::max(max_wall_shift, norm(walls_[w].point - reference_wall_points_[w]));
  }
  time_ += dt;
  ++step_;
  // Pairs approach by at most twice the largest displacement, sphere and wall by their sum: within the
  // skin every pair that can touch before the next rebuild is already in the lists.
  const double max_shift = std::sqrt(max_shift2);
  if (2.0 * max_shift > skin_ || max_shift + max_wall_shift > skin_) rebuild_neighbours();
  if (compute_forces(dt, true)) throw RunError(fmt::format("blow-up at step {}: non-finite velocity", step_));
}

void DemSystem::stop_motion() {
  Particles& p = particles_;
  for (std::size_t k = 0; k < p.size(); ++k)
    if (!p.prescribed[k]) p.velocity[k] = {}, p.angular_velocity[k] = {};
}

double DemSystem::kinetic_energy() const {
  const Particles& p = particles_;
  double e = 0;
  for (std::size_t k = 0; k < p.size(); ++k)
    if (!p.prescribed[k]) e += 0.5 * (p.mass[k] * norm2(p.velocity[k]) + p.inertia[k] * norm2(p.angular_velocity[k]));
  return e;
}

double DemSystem::elastic_energy() const {
  const Particles& p = particles_;
  double e = 0;
  for (std::size_t k = 0; k < bonds_.size(); ++k) {
    const Bond b = bond_record(k);
    const double gap = norm(branch(b.pair)) - p.radius[b.pair.i] - p.radius[b.pair.j];
    const double overlap = std::max(0.0, b.reference_gap - gap);
    e += linear_contact_energy(b.linear, b.linear.kn * overlap, b.linear_history);
    if (b.state == BondState::kIntact) e += parallel_bond_energy(b.section, b.history);
  }
  for (std::size_t k = 0; k < contacts_.size(); ++k) {
    if (!contacts_.active[k]) continue;
    const Contact c = contact_record(k);
    const double gap = norm(branch(c.pair)) - p.radius[c.pair.i] - p.radius[c.pair.j];
    e += linear_contact_energy(c.springs, c.springs.kn * std::max(0.0, params_.contact_reference_gap - gap), c.history);
  }
  for (const WallContact& c : wall_contacts_) {
    if (!c.active) continue;
    const Wall& w = walls_[c.wall];
    const double gap = dot(p.position[c.particle] - w.point, w.normal) - p.radius[c.particle];
    e += linear_contact_energy(c.springs, c.springs.kn * std::max(0.0, c.reference_gap - gap), c.history);
    if (c.tied) {
      const BondSection tie = tie_section(c);
      e += 0.5 * (c.tie_normal_force * c.tie_normal_force / tie.normal_stiffness() +
                  norm2(c.bending_moment) / tie.bending_stiffness());
    }
  }
  return e;
}

InteractionCounts DemSystem::counts() const {
  InteractionCounts c;
  const Particles& p = particles_;
  for (std::size_t b = 0; b < bonds_.size(); ++b) {
    if (bonds_.state[b] == BondState::kIntact) {
      ++c.bonds_intact;
    } else {
      ++c.bonds_broken;
      const PairKey& pair = bonds_.pair[b];
      const double gap = norm(branch(pair)) - p.radius[pair.i] - p.radius[pair.j];
      if (gap <= bonds_(b, BondColumns::reference_gap)) ++c.contacts;
    }
  }
  for (const std::uint8_t active : contacts_.active) c.contacts += active;
  for (const WallContact& k : wall_contacts_) c.wall_contacts += k.active;
  return c;
}

void DemSystem::save_checkpoint(std::ostream& out) const {
  out.write(kCheckpointMagic, sizeof kCheckpointMagic);
  write_value(out, static_cast<std::uint64_t>(particles_.size()));
  for (const double v : {dt_, stable_dt_, smallest_stable_dt_, time_, skin_}) write_value(out, v);
  write_value(out, step_);
  const Particles& p = particles_;
  for (const auto* v :
       {&p.position, &p.initial_position, &p.velocity, &p.angular_velocity, &p.rotation, &p.force, &p.torque})
    write_vector(out, *v);
  write_vector(out, p.prescribed);
  write_vector(out, walls_);
  write_vector(out, wall_forces_);
  write_vector(out, bonds());
  write_vector(out, contacts());
  write_vector(out, wall_contacts_);
  write_vector(out, breaks_);
  if (!out) throw InputError("cannot write the checkpoint");
}

void DemSystem::load_checkpoint(std::istream& in) {
  char magic[sizeof kCheckpointMagic];
  in.read(magic, sizeof magic);
  if (!in || !std::equal(magic, magic + sizeof magic, kCheckpointMagic))
    throw InputError("not a demfem DEM checkpoint");
  std::uint64_t n = 0;
  read_value(in, n);
  if (n != particles_.size())
    throw InputError(fmt::format("checkpoint holds {} spheres, the model {}", n, particles_.size()));
  for (double* v : {&dt_, &stable_dt_, &smallest_stable_dt_, &time_, &skin_}) read_value(in, *v);
  read_value(in, step_);
  const std::size_t walls = walls_.size();
  Particles& p = particles_;
  for (auto* v : {&p.position, &p.initial_position, &p.velocity, &p.angular_velocity, &p.rotation, &p.force, &p.torque})
    read_vector(in, *v);
  read_vector(in, p.prescribed);
  read_vector(in, walls_);
  read_vector(in, wall_forces_);
  std::vector<Bond> bonds;
  read_vector(in, bonds);
  std::vector<Contact> contacts;
  read_vector(in, contacts);
  read_vector(in, wall_contacts_);
  read_vector(in, breaks_);
  for (const auto* v : {&p.position, &p.velocity, &p.force})
    if (v->size() != n) throw InputError("checkpoint is corrupt (array sizes differ)");
  if (walls_.size() != walls || bonds.size() != bonds_.size())
    throw InputError(fmt::format("checkpoint holds {} walls and {} bonds, this set-up {} and {}", walls_.size(),
                                 bonds.size(), walls, bonds_.size()));
  for (std::size_t b = 0; b < bonds.size(); ++b) bonds_.set(b, bonds[b]);
  contacts_.clear();
  for (const Contact& contact : contacts) {
    contacts_.append(contact.pair);
    contacts_.set(contacts_.size() - 1, contact);
  }
  ++revision_;
  // Lists are rebuilt from the restored state; contacts carry their history over by key, and a
  // rebuild at a different step changes no force (inactive list entries carry exactly zero load).
  const double smallest = smallest_stable_dt_;
  initialized_ = true;  // wall contacts new to the rebuild get the running reference gap, as in the run
  rebuild_neighbours();
  smallest_stable_dt_ = smallest;
  initialized_ = true;
}

}  // namespace demfem::dem
