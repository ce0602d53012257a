#include "demfem/properties/permeability.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <new>
#include <type_traits>
#include <vector>

#ifdef __AVX512F__
#include <immintrin.h>
#endif

#include <fmt/format.h>

#include "demfem/common/error.hpp"
#include "demfem/properties/descriptors.hpp"

namespace demfem::properties {
namespace {

constexpr int kQ = 19;
// D3Q19: rest, then opposite pairs (2p + 1, 2p + 2): the 6 faces, the 12 edges.
constexpr int kVx[kQ] = {0, 1, -1, 0, 0, 0, 0, 1, -1, 1, -1, 1, -1, 1, -1, 0, 0, 0, 0};
constexpr int kVy[kQ] = {0, 0, 0, 1, -1, 0, 0, 1, -1, -1, 1, 0, 0, 0, 0, 1, -1, 1, -1};
constexpr int kVz[kQ] = {0, 0, 0, 0, 0, 1, -1, 0, 0, 0, 0, 1, -1, -1, 1, 1, -1, -1, 1};
constexpr int opposite(int d) { return d == 0 ? 0 : (d % 2 == 1 ? d + 1 : d - 1); }
constexpr double weight(int d) { return d == 0 ? 1.0 / 3 : (d <= 6 ? 1.0 / 18 : 1.0 / 36); }
constexpr double kMagic = 3.0 / 16;  // Lambda = (tau+ - 1/2)(tau- - 1/2): halfway bounce-back walls sit exactly midway
// Cells are updated in blocks of this many: each cell always falls in the same place of a block's vector loop
// (body or remainder), so its arithmetic, and the result, does not depend on how many threads share the blocks.
constexpr std::size_t kBlock = 256;

/// The two-relaxation-time collision of one cell (Ginzburg, Verhaeghe & d'Humieres 2008) on populations stored
/// as deviations from the rest weights (f - w_d; the rest density is subtracted so single precision keeps the
/// digits of the small velocities, properties.md §6). Guo-type forcing: u carries the half-force shift and the
/// antisymmetric part the source (1 - omega-/2) 3 w_d c_dx g.
template <class Real>
struct Collision {
  Real omega_plus, omega_minus, force, half_force;
  Real source[kQ];

  Collision(double tau, double g) {
    omega_plus = Real(1.0 / tau);
    const double om = 1.0 / (0.5 + kMagic / (tau - 0.5));
    omega_minus = Real(om);
    force = Real(g), half_force = Real(0.5 * g);
    for (int d = 0; d < kQ; ++d) source[d] = Real((1.0 - 0.5 * om) * 3.0 * weight(d) * kVx[d] * g);
  }

#pragma omp declare simd
  inline void operator()(const Real (&in)[kQ], Real (&out)[kQ]) const {
    Real rho1 = 0, jx = 0, jy = 0, jz = 0;
#pragma GCC unroll 19
    for (int d = 0; d < kQ; ++d) {
      rho1 += in[d];
      if (kVx[d]) jx += Real(kVx[d]) * in[d];
      if (kVy[d]) jy += Real(kVy[d]) * in[d];
      if (kVz[d]) jz += Real(kVz[d]) * in[d];
    }
    const Real rho = Real(1) + rho1, inv = Real(1) / rho;
    const Real ux = (jx + half_force) * inv, uy = jy * inv, uz = jz * inv;
    const Real u2 = Real(1.5) * (ux * ux + uy * uy + uz * uz);
    out[0] = in[0] - omega_plus * (in[0] - Real(weight(0)) * (rho1 - rho * u2));
#pragma GCC unroll 9
    for (int p = 0; p < 9; ++p) {
      const int d = 2 * p + 1, e = d + 1;
      const Real cu = Real(kVx[d]) * ux + Real(kVy[d]) * uy + Real(kVz[d]) * uz;
      const Real w = Real(weight(d));
      const Real eq_plus = w * (rho1 + rho * (Real(4.5) * cu * cu - u2)), eq_minus = w * rho * Real(3) * cu;
      const Real plus = omega_plus * (Real(0.5) * (in[d] + in[e]) - eq_plus);
      const Real minus = omega_minus * (Real(0.5) * (in[d] - in[e]) - eq_minus);
      out[d] = in[d] - plus - minus + source[d];
      out[e] = in[e] - plus + minus - source[d];
    }
  }
};

/// The odd step reads and writes each direction's populations in groups of this many consecutive cells (one
/// 512-bit vector of floats), a mask bit per cell (LaneGroup), where the CPU has AVX-512's masked loads and
/// stores; elsewhere cell by cell through a list of slots (slower with lane groups: 1.7x, measured here).
#ifdef __AVX512F__
constexpr bool kLaneGroups = true;
#else
constexpr bool kLaneGroups = false;
#endif
constexpr std::size_t kLanes = 16;
constexpr std::size_t kRuns = 3;
/// The odd step asks for the first run's and the own slots' cache lines of the group this many ahead: with ~40
/// lines in flight per group (a stream per direction and array) the hardware prefetchers lose track and a group
/// waits on memory; ahead the loads overlap. On the 200^3 Berea (122 MB of populations) 1.2x faster, 2 and 8
/// groups ahead or every run less; on the 100^3 (in cache) no change.
constexpr std::size_t kPrefetchGroups = 4;
using LaneMask = std::uint16_t;

/// How a group of kLanes consecutive cells exchanges its populations along each direction d in the odd step.
/// Lane by lane the slot is the neighbour's (a fluid neighbour) or the cell's own opposite slot (bounce-back,
/// the lanes of `own`; none past the lattice's last cell). The fluid neighbours of consecutive cells are mostly
/// consecutive cells, so the neighbours' slots form a few runs, slot = base + lane over the lanes of a mask:
/// each run is one masked vector access, the own slots one more, in place of an indexed access per lane (and of
/// the 72 bytes of slots per cell that access reads): the odd step 1.6x faster on the 100^3 Berea. The gather
/// merges a direction's runs in one register (a masked load each, one store to the block's buffer), the scatter
/// loads it once (a masked store each): 1.14x faster on the 200^3 Berea than a masked load and store per run
/// between memory and the buffer (the stores were the odd step's bound). Every direction has room for kRuns
/// runs (an unused one has no lanes) so the loop has no branch to mispredict: a branch per run made the whole
/// run 1.3x slower, two runs instead of three 1.04x, four 1.16x. There 97 % of the pairs of group and direction
/// have at most three runs; a direction's further ones are the group's `extra_runs` (PoreLattice::extra from
/// `first_extra`).
struct LaneGroup {
  std::uint32_t base[kQ - 1][kRuns] = {};
  LaneMask lanes[kQ - 1][kRuns] = {};
  LaneMask own[kQ - 1] = {};
  std::uint16_t extra_runs = 0;
  std::uint32_t first_extra = 0;
};
struct ExtraRun {
  std::uint32_t base;
  std::uint16_t direction;
  LaneMask lanes;
};

/// The distance between two directions' populations, in cells: the cells rounded up to whole 4 kB of floats plus
/// 192 B, so that the same cell's 19 populations fall in 19 different sets of a 4 kB-span L1 (18 x 192 B < 4 kB)
/// and the odd step's ~40 streams do not evict each other. Measured on the 200^3 Berea, one core, aligned: 1.15x
/// the MFLUPS of the cells unpadded (whose offsets fall where they may), 1.08-1.11x that of a whole number of
/// 4 kB apart; 64-448 B beyond it all alike. (2 MB pages on top were 1.1x slower.)
constexpr std::size_t kStrideRounding = 1024, kStridePadding = 48;
std::size_t padded_stride(std::size_t cells) {
  return (cells + kStrideRounding - 1) / kStrideRounding * kStrideRounding + kStridePadding;
}

/// The percolating pore space as a list of cells (image order, x fastest) and, for the in-place AA pattern
/// (Bailey et al. 2009; the sparse list-aa kernel of Wittmann et al.), where each cell exchanges its population
/// along d in the odd step: slot d of the neighbour x + c_d when that is fluid, else its own slot opposite(d)
/// (halfway bounce-back on the solid and the four side faces; x is periodic). Populations are stored by
/// direction (slot d of cell c at d x cells + c, after kLanes leading values: a run's base, slot - lane +
/// kLanes, is never negative); the slots by groups of cells (LaneGroup) or, without kLaneGroups, per cell.
struct PoreLattice {
  std::size_t cells = 0;
  std::size_t stride = 0;  ///< from one direction's populations to the next's (padded_stride)
  std::vector<std::int32_t> slice;  ///< x of each cell
  std::vector<std::int64_t> voxel;  ///< image index of each cell
  std::vector<LaneGroup> groups;    ///< cells kLanes g .. kLanes g + kLanes - 1
  std::vector<ExtraRun> extra;
  std::vector<std::uint32_t> slot;   ///< without kLaneGroups: cells x (kQ - 1), the slot along d = 1..18, per cell
  std::vector<std::uint32_t> fluid;  ///< per cell: bit d - 1 where its neighbour along d is fluid

  std::uint32_t exchange(int d, std::size_t c) const {
    if (!kLaneGroups) return slot[c * (kQ - 1) + std::size_t(d - 1)];
    const LaneGroup& group = groups[c / kLanes];
    const std::uint32_t lane = std::uint32_t(c % kLanes), bit = 1u << lane;
    for (std::size_t r = 0; r < kRuns; ++r)
      if (group.lanes[d - 1][r] & bit) return group.base[d - 1][r] + lane - std::uint32_t(kLanes);
    for (std::size_t r = group.first_extra; r < group.first_extra + group.extra_runs; ++r)
      if (extra[r].direction == d && (extra[r].lanes & bit)) return extra[r].base + lane - std::uint32_t(kLanes);
    return std::uint32_t(std::size_t(opposite(d)) * stride + c);
  }
  bool fluid_neighbour(int d, std::size_t c) const { return fluid[c] >> (d - 1) & 1; }
};

PoreLattice pore_lattice(const meshing::VoxelImage& image, bool periodic_sides) {
  const std::int64_t nx = image.nx(), ny = image.ny(), nz = image.nz();
  // Only the pore space that joins both x faces carries flow; pockets and dead clusters are left out (they add no
  // flux and slow the convergence).
  const std::vector<std::uint8_t> inlet = wet_from_face(image, 0, periodic_sides), outlet = wet_from_face(image, nx - 1, periodic_sides);
  std::vector<std::int32_t> cell_of(image.size(), -1);
  PoreLattice lattice;
  for (std::size_t v = 0; v < image.size(); ++v)
    if (inlet[v] && outlet[v]) {
      cell_of[v] = std::int32_t(lattice.cells++);
      lattice.slice.push_back(std::int32_t(std::int64_t(v) % nx));
      lattice.voxel.push_back(std::int64_t(v));
    }
  const std::size_t n = lattice.cells;
  lattice.stride = padded_stride(n);
  // A run's base, up to kQ stride + kLanes, is 32 bits.
  constexpr std::size_t most = (4294967296ull - 2 * kLanes) / kQ - kStrideRounding - kStridePadding;
  if (n > most) throw InputError(fmt::format("lbm: the pore space has {} cells, more than the solver addresses ({})", n, most));
  lattice.groups.resize(kLaneGroups ? (n + kLanes - 1) / kLanes : 0);
  lattice.slot.resize(kLaneGroups ? 0 : (kQ - 1) * n);
  lattice.fluid.assign(n, 0);
  for (std::size_t g = 0; g < (n + kLanes - 1) / kLanes; ++g) {
    LaneGroup scratch, &group = kLaneGroups ? lattice.groups[g] : scratch;
    group.first_extra = std::uint32_t(lattice.extra.size());
    const std::size_t lanes = std::min(kLanes, n - g * kLanes);
    for (int d = 1; d < kQ; ++d) {
      std::array<std::pair<std::uint32_t, LaneMask>, kLanes> runs;
      std::size_t count = 0;
      for (std::size_t lane = 0; lane < lanes; ++lane) {
        const std::size_t c = g * kLanes + lane;
        const std::int64_t v = lattice.voxel[c], i = v % nx, j = v / nx % ny, k = v / (nx * ny);
        const auto wrap = [](std::int64_t a, std::int64_t size) { return (a % size + size) % size; };
        std::int64_t a = wrap(i + kVx[d], nx), b = j + kVy[d], e = k + kVz[d];
        if (periodic_sides) b = wrap(b, ny), e = wrap(e, nz);
        const std::int32_t neighbour = (b < 0 || e < 0 || b >= ny || e >= nz) ? -1 : cell_of[image.index(a, b, e)];
        const auto bit = LaneMask(1u << lane);
        if (!kLaneGroups)
          lattice.slot[c * (kQ - 1) + std::size_t(d - 1)] =
              std::uint32_t(neighbour >= 0 ? std::size_t(d) * lattice.stride + std::size_t(neighbour)
                                           : std::size_t(opposite(d)) * lattice.stride + c);
        if (neighbour < 0) {  // bounce-back: the own slot
          group.own[d - 1] = LaneMask(group.own[d - 1] | bit);
          continue;
        }
        lattice.fluid[c] |= 1u << (d - 1);
        const auto base = std::uint32_t(std::size_t(d) * lattice.stride + std::size_t(neighbour) + kLanes - lane);
        std::size_t run = 0;
        while (run < count && runs[run].first != base) ++run;
        if (run == count) runs[count++] = {base, LaneMask(0)};
        runs[run].second = LaneMask(runs[run].second | bit);
      }
      for (std::size_t r = 0; r < count; ++r) {
        if (r < kRuns) {
          group.base[d - 1][r] = runs[r].first, group.lanes[d - 1][r] = runs[r].second;
        } else if (kLaneGroups) {
          lattice.extra.push_back({runs[r].first, std::uint16_t(d), runs[r].second});
          ++group.extra_runs;
        }
      }
    }
  }
  return lattice;
}

/// Interpolated bounce-back on the links from a cell c into the solid along d whose wall lies at a fraction q
/// of the link: the central linear interpolation (CLI) of Ginzburg, Verhaeghe & d'Humieres (2008), with which
/// the two-relaxation-time k does not depend on tau, for the population coming back,
///   f_opp(d)(c) = f*_d(c) + kappa [f*_d(c - c_d) - f*_opp(d)(c)],  kappa = (1 - 2q) / (1 + 2q)
/// (f* post-collision; q = 1/2 is halfway bounce-back). Where c - c_d is solid too the linear rule of Bouzidi,
/// Firdaouss & Lallemand (2001) for q >= 1/2 stands in, f*_d(c) / 2q + (1 - 1/2q) f*_opp(d)(c), and halfway
/// for q < 1/2. After either step of the AA pattern every one of these sits where its next reader finds it: the
/// halfway value f*_d(c) in the slot of the link's own returning population (`target`), the other two in the
/// slots through which they stream to a fluid cell (`behind`, `opposite`, which depend on the step's parity).
/// So each link is a weighted sum of three stored values written over the halfway one (equal rest weights: the
/// deviations combine alike). The rule creates or destroys the mass it returns beyond the halfway value; the
/// cell's rest population gives it back, so mass is conserved (the plane fluxes of the convergence test stay
/// exact) and momentum untouched. A cell's links are read before any is written: the `opposite` of one can be
/// the `target` of another of the same cell (a one-voxel gap between two walls), never of another cell.
struct WallLinks {
  struct Slots {
    std::uint32_t target, behind, opposite;
  };
  std::vector<Slots> slots[2];                 ///< [0]: after an odd step (natural layout), [1]: after an even one
  std::vector<std::array<float, 2>> weight;    ///< of target and behind; opposite's is 1 minus both
  std::vector<std::uint32_t> cell;             ///< cells with links, ascending
  std::vector<std::uint32_t> first;            ///< cell i's links are first[i] .. first[i + 1] - 1
  std::size_t size() const { return weight.size(); }
};

/// Where the incoming population e of cell c is stored after an odd step (its own slot) and after an even one
/// (the slot its neighbour upstream wrote it to, or its own opposite slot after a bounce-back).
std::uint32_t incoming_after_odd(const PoreLattice& lattice, int e, std::size_t c) {
  return std::uint32_t(std::size_t(e) * lattice.stride + c);
}
std::uint32_t incoming_after_even(const PoreLattice& lattice, int e, std::size_t c) {
  return e == 0 ? std::uint32_t(c) : lattice.exchange(opposite(e), c);
}

/// Entry of the segment p + t v (t in [0, 1]) into sphere (centre m, radius r), or 2 when it does not enter;
/// -1 when p lies inside (a pore voxel's centre in the solid: image and spheres disagree).
double link_entry(const std::array<double, 3>& p, const std::array<double, 3>& v, const std::array<double, 3>& m, double r) {
  const double ax = p[0] - m[0], ay = p[1] - m[1], az = p[2] - m[2];
  const double c = ax * ax + ay * ay + az * az - r * r;
  if (c < -1e-9 * r * r) return -1;
  const double a = v[0] * v[0] + v[1] * v[1] + v[2] * v[2], b = ax * v[0] + ay * v[1] + az * v[2];
  const double discriminant = b * b - a * c;
  if (b >= 0 || discriminant < 0) return 2;
  const double t = (-b - std::sqrt(discriminant)) / a;
  return t <= 1 + 1e-9 ? std::max(t, 0.0) : 2;
}

WallLinks wall_links(const meshing::VoxelImage& image, const PoreLattice& lattice, const LbmOptions& options) {
  WallLinks links;
  if (options.wall_spheres.empty()) return links;
  const std::int64_t n[3] = {image.nx(), image.ny(), image.nz()};
  const bool periodic[3] = {true, options.periodic_sides, options.periodic_sides};
  // Spheres (and their periodic images) binned by the cells of edge kBin their box, grown by the longest link,
  // overlaps: a cell's bin lists every sphere one of its links can enter.
  constexpr std::int64_t kBin = 4;
  const std::int64_t bins[3] = {(n[0] + kBin - 1) / kBin, (n[1] + kBin - 1) / kBin, (n[2] + kBin - 1) / kBin};
  std::vector<std::vector<std::array<double, 5>>> bin(std::size_t(bins[0] * bins[1] * bins[2]));
  for (const Sphere& s : options.wall_spheres)
    for (int sx = -1; sx <= 1; ++sx)
      for (int sy = -1; sy <= 1; ++sy)
        for (int sz = -1; sz <= 1; ++sz) {
          const int shift[3] = {sx, sy, sz};
          // The last entry marks a periodic image: the image's solid is the spheres' union inside the box, so only a
          // sphere itself can contradict a pore voxel, and its images only give the walls of links across the faces.
          std::array<double, 5> at{s.x + sx * double(n[0]), s.y + sy * double(n[1]), s.z + sz * double(n[2]), s.r,
                                   double(sx != 0 || sy != 0 || sz != 0)};
          std::int64_t lo[3], hi[3];
          bool inside = true;
          for (int a = 0; a < 3; ++a) {
            if (shift[a] != 0 && !periodic[a]) inside = false;
            lo[a] = std::max<std::int64_t>(0, std::int64_t(std::floor((at[std::size_t(a)] - s.r - 1.5) / kBin)));
            hi[a] = std::min<std::int64_t>(bins[a] - 1, std::int64_t(std::floor((at[std::size_t(a)] + s.r + 1.5) / kBin)));
            if (lo[a] > hi[a]) inside = false;
          }
          if (!inside) continue;
          for (std::int64_t k = lo[2]; k <= hi[2]; ++k)
            for (std::int64_t j = lo[1]; j <= hi[1]; ++j)
              for (std::int64_t i = lo[0]; i <= hi[0]; ++i) bin[std::size_t((k * bins[1] + j) * bins[0] + i)].push_back(at);
        }
  for (std::size_t c = 0; c < lattice.cells; ++c) {
    const std::int64_t v = lattice.voxel[c], i = v % n[0], j = v / n[0] % n[1], k = v / (n[0] * n[1]);
    for (int d = 1; d < kQ; ++d) {
      if (lattice.fluid_neighbour(d, c)) continue;
      std::int64_t at[3] = {i + kVx[d], j + kVy[d], k + kVz[d]};
      bool in_box = true, across_a_face = false;
      for (int a = 0; a < 3; ++a) {
        across_a_face = across_a_face || at[a] < 0 || at[a] >= n[a];
        if (periodic[a]) at[a] = (at[a] % n[a] + n[a]) % n[a];
        in_box = in_box && at[a] >= 0 && at[a] < n[a];
      }
      // The side faces, and pore voxels the flow does not reach, keep the halfway rule.
      if (!in_box || image.data[std::size_t(image.index(at[0], at[1], at[2]))] == 0) continue;
      const std::array<double, 3> p{i + 0.5, j + 0.5, k + 0.5}, dir{double(kVx[d]), double(kVy[d]), double(kVz[d])};
      double q = 2;
      for (const std::array<double, 5>& s : bin[std::size_t(((k / kBin) * bins[1] + j / kBin) * bins[0] + i / kBin)]) {
        const double t = link_entry(p, dir, {s[0], s[1], s[2]}, s[3]);
        if (t < 0 && s[4] != 0) continue;
        if (t < 0)
          throw InputError(fmt::format("lbm wall spheres: the pore voxel ({}, {}, {}) has its centre in the sphere at ({}, {}, {}) "
                                       "of radius {}: the image is not the spheres' union",
                                       i, j, k, s[0], s[1], s[2], s[3]));
        q = std::min(q, t);
      }
      // Across a periodic face of an image that is not periodic there (a sphere cut by the face, none at the other
      // side) the solid ends at the face: halfway.
      if (q > 1 && across_a_face) continue;
      if (q > 1)
        throw InputError(fmt::format("lbm wall spheres: the solid voxel ({}, {}, {}) next to the pore lies in no sphere: the image "
                                     "is not the spheres' union",
                                     at[0], at[1], at[2]));
      const bool behind_is_fluid = lattice.fluid_neighbour(opposite(d), c);
      std::array<float, 2> w;  // of target and behind (opposite: 1 minus both)
      if (behind_is_fluid) {
        w = {1, float((1 - 2 * q) / (1 + 2 * q))};
      } else if (q >= 0.5) {
        w = {float(0.5 / q), 0};
      } else {
        continue;  // nothing to interpolate with: halfway
      }
      if (links.cell.empty() || links.cell.back() != c) {
        links.cell.push_back(std::uint32_t(c));
        links.first.push_back(std::uint32_t(links.size()));
      }
      const std::size_t behind = lattice.exchange(opposite(d), c) % lattice.stride;
      links.weight.push_back(w);
      // f*_opp(d)(c) streams to c - c_d, or comes back to c itself when that is solid too.
      links.slots[0].push_back({incoming_after_odd(lattice, opposite(d), c), incoming_after_odd(lattice, d, c),
                                behind_is_fluid ? incoming_after_odd(lattice, opposite(d), behind) : incoming_after_odd(lattice, d, c)});
      links.slots[1].push_back({incoming_after_even(lattice, opposite(d), c), incoming_after_even(lattice, d, c),
                                behind_is_fluid ? incoming_after_even(lattice, opposite(d), behind) : incoming_after_even(lattice, d, c)});
    }
  }
  links.first.push_back(std::uint32_t(links.size()));
  return links;
}

/// Zeroed memory whose first value starts a cache line: the populations (kLanes values, one line of floats, after
/// it) then start lines too, and so does every group of kLanes cells (padded_stride is a multiple of kLanes), so
/// the even step and a group's own slots touch one line per vector instead of two (on std::vector's 16 B
/// alignment the merged gather ran 1.08x slower than the unmerged one aligned, 1.14x faster once aligned: 200^3).
template <class T>
struct CacheLineAllocator {
  using value_type = T;
  static constexpr std::align_val_t kLine{64};
  CacheLineAllocator() = default;
  template <class U>
  CacheLineAllocator(const CacheLineAllocator<U>&) {}
  T* allocate(std::size_t n) { return static_cast<T*>(::operator new(n * sizeof(T), kLine)); }
  void deallocate(T* p, std::size_t) { ::operator delete(p, kLine); }
  template <class U>
  bool operator==(const CacheLineAllocator<U>&) const { return true; }
  template <class U>
  bool operator!=(const CacheLineAllocator<U>&) const { return false; }
};

#ifdef __AVX512F__
/// The values of kLanes consecutive cells in one register (two for double), moved by masked AVX-512 loads and
/// stores: a lane whose bit is clear is not touched in memory (a mask with no lane touches no memory at all).
template <class Real>
struct Lanes;
template <>
struct Lanes<float> {
  __m512 v;
  static Lanes load(const float* from) { return {_mm512_loadu_ps(from)}; }
  static Lanes load(LaneMask lanes, const float* from) { return {_mm512_maskz_loadu_ps(__mmask16(lanes), from)}; }
  void merge(LaneMask lanes, const float* from) { v = _mm512_mask_loadu_ps(v, __mmask16(lanes), from); }
  void store(float* to) const { _mm512_storeu_ps(to, v); }
  void store(LaneMask lanes, float* to) const { _mm512_mask_storeu_ps(to, __mmask16(lanes), v); }
};
template <>
struct Lanes<double> {
  static_assert(kLanes == 16, "two vectors of 8 doubles");
  __m512d low, high;
  static Lanes load(const double* from) { return {_mm512_loadu_pd(from), _mm512_loadu_pd(from + 8)}; }
  static Lanes load(LaneMask lanes, const double* from) {
    return {_mm512_maskz_loadu_pd(__mmask8(lanes), from), _mm512_maskz_loadu_pd(__mmask8(lanes >> 8), from + 8)};
  }
  void merge(LaneMask lanes, const double* from) {
    low = _mm512_mask_loadu_pd(low, __mmask8(lanes), from), high = _mm512_mask_loadu_pd(high, __mmask8(lanes >> 8), from + 8);
  }
  void store(double* to) const { _mm512_storeu_pd(to, low), _mm512_storeu_pd(to + 8, high); }
  void store(LaneMask lanes, double* to) const {
    _mm512_mask_storeu_pd(to, __mmask8(lanes), low), _mm512_mask_storeu_pd(to + 8, __mmask8(lanes >> 8), high);
  }
};
#endif

/// The AA pattern in place on one array of kQ x cells populations (structure of arrays). After an odd step the
/// array holds the incoming populations of every cell in its own slots (the state measured); the even step
/// collides them in place into the opposite slots, the odd step reads and writes the neighbours' slots.
template <class Real>
class AaLattice {
 public:
  AaLattice(const PoreLattice& lattice, const Collision<Real>& collision, const WallLinks& walls)
      : lattice_(lattice), collision_(collision), walls_(walls), storage_(kLanes + kQ * lattice.stride + kLanes), f_(storage_.data() + kLanes) {}

  void two_steps() {
    local_sweep();
    bounce_back_at_walls(1);
    exchange_sweep();
    bounce_back_at_walls(0);
  }
  /// The incoming populations d of every cell as deviations from the rest weight (valid after two_steps).
  const Real* deviations(int d) const { return f_ + std::size_t(d) * lattice_.stride; }
  /// The incoming population d of cell c as its deviation, to read or to set (a start): the state after an odd step.
  Real& deviation(int d, std::size_t c) { return f_[std::size_t(d) * lattice_.stride + c]; }

 private:
  /// Even step: every cell's populations are its own slots, contiguous across cells: one vector loop.
  void local_sweep() {
    const std::size_t n = lattice_.cells, stride = lattice_.stride;
    const auto blocks = std::int64_t((n + kBlock - 1) / kBlock);
    Real* f = f_;
    const Collision<Real>& collide = collision_;
#pragma omp parallel for schedule(static)
    for (std::int64_t b = 0; b < blocks; ++b) {
      const std::size_t begin = std::size_t(b) * kBlock, end = std::min(n, begin + kBlock);
#pragma omp simd
      for (std::size_t c = begin; c < end; ++c) {
        Real in[kQ], out[kQ];
#pragma GCC unroll 19
        for (int d = 0; d < kQ; ++d) in[d] = f[std::size_t(d) * stride + c];
        collide(in, out);
#pragma GCC unroll 19
        for (int d = 0; d < kQ; ++d) f[std::size_t(opposite(d)) * stride + c] = out[d];
      }
    }
  }

  using Buffer = Real[kQ][kBlock];

  /// Odd step: the populations are the neighbours' slots. Gathered into a block buffer, collided there in one
  /// vector loop, scattered back.
  void exchange_sweep() {
    const std::size_t n = lattice_.cells;
    const auto blocks = std::int64_t((n + kBlock - 1) / kBlock);
    Real* f = f_;
    const Collision<Real>& collide = collision_;
#pragma omp parallel for schedule(static)
    for (std::int64_t b = 0; b < blocks; ++b) {
      const std::size_t begin = std::size_t(b) * kBlock, end = std::min(n, begin + kBlock), m = end - begin;
      alignas(64) Buffer buffer;
#pragma omp simd
      for (std::size_t i = 0; i < m; ++i) buffer[0][i] = f[begin + i];
      gather(begin, m, buffer);
#pragma omp simd
      for (std::size_t i = 0; i < m; ++i) {
        Real in[kQ], out[kQ];
#pragma GCC unroll 19
        for (int d = 0; d < kQ; ++d) in[d] = buffer[d][i];
        collide(in, out);
#pragma GCC unroll 19
        for (int d = 0; d < kQ; ++d) buffer[d][i] = out[d];
      }
#pragma omp simd
      for (std::size_t i = 0; i < m; ++i) f[begin + i] = buffer[0][i];
      scatter(begin, m, buffer);
    }
  }

  /// Into buffer[opposite(d)][i], for every direction d = 1..18, what the block's cell begin + i receives along
  /// opposite(d): the content of its exchange slot along d. With kLaneGroups a group's 16 values are merged in
  /// one register from its own slots and its runs by masked loads (each lane has one source) and stored once,
  /// then its extra runs; the lines of the group kPrefetchGroups ahead are asked for.
  void gather(std::size_t begin, std::size_t m, Buffer& buffer) const {
#ifdef __AVX512F__
    const std::size_t n = lattice_.cells, stride = lattice_.stride;
    const Real* storage = storage_.data();
    for (std::size_t i = 0; i < m; i += kLanes) {
      const std::size_t c0 = begin + i;
      const LaneGroup& group = lattice_.groups[c0 / kLanes];
      if (c0 + kPrefetchGroups * kLanes < n) {
        const LaneGroup& ahead = lattice_.groups[c0 / kLanes + kPrefetchGroups];
#pragma GCC unroll 18
        for (int d = 1; d < kQ; ++d) {
          __builtin_prefetch(storage + ahead.base[d - 1][0]);
          __builtin_prefetch(f_ + std::size_t(opposite(d)) * stride + c0 + kPrefetchGroups * kLanes);
        }
      }
#pragma GCC unroll 18
      for (int d = 1; d < kQ; ++d) {
        Lanes<Real> values = Lanes<Real>::load(group.own[d - 1], f_ + std::size_t(opposite(d)) * stride + c0);
#pragma GCC unroll 3
        for (std::size_t r = 0; r < kRuns; ++r) values.merge(group.lanes[d - 1][r], storage + group.base[d - 1][r]);
        values.store(&buffer[opposite(d)][i]);
      }
      for (std::size_t r = group.first_extra; r < group.first_extra + group.extra_runs; ++r) {
        const ExtraRun& run = lattice_.extra[r];
        Lanes<Real>::load(run.lanes, storage + run.base).store(run.lanes, &buffer[opposite(run.direction)][i]);
      }
    }
#else
    const std::uint32_t* slot = lattice_.slot.data() + begin * (kQ - 1);
    for (std::size_t i = 0; i < m; ++i, slot += kQ - 1)
#pragma GCC unroll 18
      for (int d = 1; d < kQ; ++d) buffer[opposite(d)][i] = f_[slot[d - 1]];
#endif
  }

  /// The collided buffer[d][i] back into the exchange slots along d of the block's cells: the reverse of gather,
  /// a group's direction loaded once and stored by masked stores into its own slots and runs.
  void scatter(std::size_t begin, std::size_t m, const Buffer& buffer) {
#ifdef __AVX512F__
    const std::size_t stride = lattice_.stride;
    Real* storage = storage_.data();
    for (std::size_t i = 0; i < m; i += kLanes) {
      const std::size_t c0 = begin + i;
      const LaneGroup& group = lattice_.groups[c0 / kLanes];
#pragma GCC unroll 18
      for (int d = 1; d < kQ; ++d) {
        const Lanes<Real> values = Lanes<Real>::load(&buffer[d][i]);
        values.store(group.own[d - 1], f_ + std::size_t(opposite(d)) * stride + c0);
#pragma GCC unroll 3
        for (std::size_t r = 0; r < kRuns; ++r) values.store(group.lanes[d - 1][r], storage + group.base[d - 1][r]);
      }
      for (std::size_t r = group.first_extra; r < group.first_extra + group.extra_runs; ++r) {
        const ExtraRun& run = lattice_.extra[r];
        Lanes<Real>::load(&buffer[run.direction][i]).store(run.lanes, storage + run.base);
      }
    }
#else
    const std::uint32_t* slot = lattice_.slot.data() + begin * (kQ - 1);
    for (std::size_t i = 0; i < m; ++i, slot += kQ - 1)
#pragma GCC unroll 18
      for (int d = 1; d < kQ; ++d) f_[slot[d - 1]] = buffer[d][i];
#endif
  }

  /// The interpolated bounce-back (WallLinks) after a step of the given parity (0: odd, 1: even).
  void bounce_back_at_walls(int parity) {
    const auto cells = std::int64_t(walls_.cell.size());
    Real* f = f_;
    const WallLinks& w = walls_;
    const WallLinks::Slots* slots = w.slots[parity].data();
#pragma omp parallel for schedule(static)
    for (std::int64_t i = 0; i < cells; ++i) {
      Real returning[kQ];
      double created = 0;
      const std::uint32_t begin = w.first[std::size_t(i)], end = w.first[std::size_t(i) + 1];
      for (std::uint32_t l = begin; l < end; ++l) {
        const WallLinks::Slots& at = slots[l];
        const double a = w.weight[l][0], b = w.weight[l][1], halfway = double(f[at.target]);
        returning[l - begin] = Real(a * halfway + b * double(f[at.behind]) + (1 - a - b) * double(f[at.opposite]));
        created += double(returning[l - begin]) - halfway;
      }
      for (std::uint32_t l = begin; l < end; ++l) f[slots[l].target] = returning[l - begin];
      f[w.cell[std::size_t(i)]] = Real(double(f[w.cell[std::size_t(i)]]) - created);  // the rest population, both parities
    }
  }

  const PoreLattice& lattice_;
  Collision<Real> collision_;
  const WallLinks& walls_;
  /// kLanes values before the populations (PoreLattice) and after them: every masked access's 16 lanes lie in it,
  /// those it does not touch included (a checker need not know the mask).
  std::vector<Real, CacheLineAllocator<Real>> storage_;
  Real* f_;
};

/// The velocities (with the half-force shift) of the cells begin .. begin + m - 1 (at most kBlock) from their
/// incoming populations after an odd step, and what each received across the planes x -/+ 1/2 in the last
/// streaming (from a fluid cell there, not a bounce-back): vector loops direction by direction.
struct BlockFlow {
  double ux[kBlock], uy[kBlock], uz[kBlock], from_below[kBlock], from_above[kBlock];
};
template <class Real>
void block_flow(const AaLattice<Real>& state, const PoreLattice& lattice, std::size_t begin, std::size_t m, double g, BlockFlow& out) {
  double rho[kBlock] = {}, jx[kBlock] = {}, jy[kBlock] = {}, jz[kBlock] = {};
  std::fill(out.from_below, out.from_below + m, 0.0);
  std::fill(out.from_above, out.from_above + m, 0.0);
  const std::uint32_t* fluid = lattice.fluid.data() + begin;
  for (int d = 0; d < kQ; ++d) {
    const Real* deviation = state.deviations(d) + begin;
    // Deviations across the planes, so the rest weights of the two crossing directions cancel.
    double* crossed = kVx[d] > 0 ? out.from_below : out.from_above;
    const std::uint32_t upstream = d == 0 ? 0u : 1u << (opposite(d) - 1);
#pragma omp simd
    for (std::size_t i = 0; i < m; ++i) {
      const double fd = double(deviation[i]) + weight(d);
      rho[i] += fd, jx[i] += kVx[d] * fd, jy[i] += kVy[d] * fd, jz[i] += kVz[d] * fd;
      if (kVx[d] != 0 && (fluid[i] & upstream)) crossed[i] += fd - weight(d);
    }
  }
#pragma omp simd
  for (std::size_t i = 0; i < m; ++i) out.ux[i] = (jx[i] + 0.5 * g) / rho[i], out.uy[i] = jy[i] / rho[i], out.uz[i] = jz[i] / rho[i];
}

/// k, tortuosity and the flux through every plane between x slices, from the state after an odd step. The plane
/// flux counts the populations that crossed it in the last streaming (mass conservation makes it the same for
/// every plane at steady state, which the nodal velocities do not show as sharply). Sums in cell order, so the
/// result does not depend on the thread count.
template <class Real>
void measure(const AaLattice<Real>& state, const PoreLattice& lattice, std::int64_t nx, double image_voxels, double g,
             double nu, PermeabilityResult& result) {
  double flux = 0, magnitude = 0;
  std::vector<double> into_from_below(std::size_t(nx), 0.0), into_from_above(std::size_t(nx), 0.0);
  BlockFlow flow;
  for (std::size_t begin = 0; begin < lattice.cells; begin += kBlock) {
    const std::size_t m = std::min(kBlock, lattice.cells - begin);
    block_flow(state, lattice, begin, m, g, flow);
    double speed[kBlock];
#pragma omp simd
    for (std::size_t i = 0; i < m; ++i) speed[i] = std::sqrt(flow.ux[i] * flow.ux[i] + flow.uy[i] * flow.uy[i] + flow.uz[i] * flow.uz[i]);
    for (std::size_t i = 0; i < m; ++i) {
      flux += flow.ux[i], magnitude += speed[i];
      into_from_below[std::size_t(lattice.slice[begin + i])] += flow.from_below[i];
      into_from_above[std::size_t(lattice.slice[begin + i])] += flow.from_above[i];
    }
  }
  result.permeability = nu * flux / image_voxels / g;
  result.tortuosity = magnitude / flux;
  // Plane x - 1/2 (periodic): what slice x received from below minus what slice x - 1 received from above.
  std::vector<double> plane(static_cast<std::size_t>(nx));
  double mean = 0;
  for (std::int64_t x = 0; x < nx; ++x) {
    plane[std::size_t(x)] = into_from_below[std::size_t(x)] - into_from_above[std::size_t((x + nx - 1) % nx)];
    mean += plane[std::size_t(x)] / double(nx);
  }
  result.flux_nonuniformity = 0;
  for (double q : plane) result.flux_nonuniformity = std::max(result.flux_nonuniformity, std::abs(q - mean) / std::abs(mean));
}

/// The relaxation time that balances the two slow processes of a body-force run from rest: the viscous
/// start-up of the flow in a pore, ~ r_h^2 / nu, and the build-up of the pressure that evens the flux along x,
/// a diffusion with coefficient c_s^2 k / (nu phi) over the length L_x, ~ L_x^2 nu phi / (c_s^2 k). With the
/// Kozeny-Carman estimate k = phi r_h^2 / 5 (r_h = pore volume / wall area, the walls being the bounce-back
/// faces the lattice sees) they are equal at nu = (2 c_s / sqrt 5) r_h^2 / L_x. Held to tau 0.55-1: below
/// 0.55 the slow relaxation of the odd moments (tau- = 1/2 + Lambda / (tau - 1/2)) takes over, above 1 nothing
/// is gained. Measured (100^3 Berea): 2,900 steps at 0.55 against 21,400 at 1; a 20-voxel duct: 1 (capped).
double balanced_tau(const PoreLattice& lattice, std::int64_t nx) {
  std::size_t walls = 0;
  for (std::size_t c = 0; c < lattice.cells; ++c)
    for (int d = 1; d <= 6; ++d) walls += lattice.fluid_neighbour(d, c) ? 0 : 1;
  if (walls == 0) return 1.0;  // no wall at all: a uniform acceleration, any tau
  const double hydraulic_radius = double(lattice.cells) / double(walls);
  const double nu = 2.0 / std::sqrt(3.0 * 5.0) * hydraulic_radius * hydraulic_radius / double(nx);
  return std::clamp(0.5 + 3.0 * nu, 0.55, 1.0);
}

/// Sets every cell at a voxel that was fluid in `start` to its populations there; returns how many were.
template <class Real>
std::size_t warm_start(AaLattice<Real>& state, const PoreLattice& lattice, const meshing::VoxelImage& image, const LbmWarmStart& start) {
  const std::int64_t nx = image.nx(), ny = image.ny();
  if (start.dims[0] != nx || start.dims[1] != ny) return 0;
  const std::size_t old_cells = start.voxel.size();
  std::vector<std::int32_t> old_cell(std::size_t(nx * ny * start.dims[2]), -1);
  for (std::size_t c = 0; c < old_cells; ++c) old_cell[std::size_t(start.voxel[c])] = std::int32_t(c);
  std::size_t set = 0;
  for (std::size_t c = 0; c < lattice.cells; ++c) {
    // The same (x, y, z) in both images: the same index as long as z is inside the old one.
    const std::int64_t v = lattice.voxel[c];
    if (v / (nx * ny) >= start.dims[2] || old_cell[std::size_t(v)] < 0) continue;
    const std::size_t old = std::size_t(old_cell[std::size_t(v)]);
    for (int d = 0; d < kQ; ++d) state.deviation(d, c) = Real(start.deviation[std::size_t(d) * old_cells + old]);
    ++set;
  }
  return set;
}

template <class Real>
PermeabilityResult run(const meshing::VoxelImage& image, const LbmOptions& options, const PoreLattice& lattice,
                       const std::function<void(std::size_t, double)>& progress, const LbmWarmStart* from, LbmWarmStart* end) {
  PermeabilityResult result;
  result.tau = options.tau > 0 ? options.tau : balanced_tau(lattice, image.nx());
  result.percolating_porosity = double(lattice.cells) / double(image.size());
  const double slot_bytes = double(lattice.groups.size() * sizeof(LaneGroup) + lattice.extra.size() * sizeof(ExtraRun) +
                                   lattice.slot.size() * sizeof(std::uint32_t));
  result.bytes_per_cell = double(kQ * sizeof(Real) + sizeof(std::int32_t) + sizeof(std::int64_t) + sizeof(std::uint32_t)) +
                          slot_bytes / double(lattice.cells);
  // Per fluid update on average: the populations read and written in place each step, the slots in odd steps.
  result.bytes_per_update = double(2 * kQ * sizeof(Real)) + 0.5 * slot_bytes / double(lattice.cells);
  const double nu = (result.tau - 0.5) / 3.0;
  const WallLinks walls = wall_links(image, lattice, options);
  result.interpolated_links = walls.size();
  // The sphere walls add their links (both parities' slots and the weights, the cells' ranges) to what is held,
  // and per step one parity's slots, the weights, three populations read and one written per link, and each
  // linked cell's range and rest population.
  const double links = double(walls.size()), linked_cells = double(walls.cell.size()), cells = double(lattice.cells);
  const double slots = sizeof(WallLinks::Slots), weights = sizeof(std::array<float, 2>), index = sizeof(std::uint32_t);
  result.bytes_per_cell += (links * (2 * slots + weights) + linked_cells * 2 * index) / cells;
  result.bytes_per_update += (links * (slots + weights + 4 * sizeof(Real)) + linked_cells * (2 * index + 2 * sizeof(Real))) / cells;
  AaLattice<Real> state(lattice, Collision<Real>(result.tau, options.force), walls);
  if (from) result.warm_started = double(warm_start(state, lattice, image, *from)) / double(lattice.cells);
  double previous = std::numeric_limits<double>::quiet_NaN();
  const auto start = std::chrono::steady_clock::now();
  for (std::size_t s = 2; s <= options.max_steps; s += 2) {
    state.two_steps();
    result.steps = s;
    if (s % options.check_every != 0) continue;
    measure(state, lattice, image.nx(), double(image.size()), options.force, nu, result);
    result.relative_change = std::abs(result.permeability - previous) / std::abs(result.permeability);
    previous = result.permeability;
    if (progress) progress(s, result.permeability);
    if (result.relative_change < options.tolerance && result.flux_nonuniformity < options.flux_tolerance) {
      result.converged = true;
      break;
    }
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (options.keep_velocity) {
    result.velocity.assign(3 * image.size(), 0.0);
    BlockFlow flow;
    for (std::size_t begin = 0; begin < lattice.cells; begin += kBlock) {
      const std::size_t m = std::min(kBlock, lattice.cells - begin);
      block_flow(state, lattice, begin, m, options.force, flow);
      for (std::size_t i = 0; i < m; ++i) {
        double* u = &result.velocity[3 * std::size_t(lattice.voxel[begin + i])];
        u[0] = flow.ux[i], u[1] = flow.uy[i], u[2] = flow.uz[i];
      }
    }
  }
  result.mflups = double(lattice.cells) * double(result.steps) / std::max(result.seconds, 1e-9) / 1e6;
  if (end) {
    end->dims = image.dims;
    end->voxel = lattice.voxel;
    end->deviation.resize(kQ * lattice.cells);
    for (int d = 0; d < kQ; ++d)
      for (std::size_t c = 0; c < lattice.cells; ++c) end->deviation[std::size_t(d) * lattice.cells + c] = float(state.deviation(d, c));
  }
  return result;
}

}  // namespace

void LbmOptions::validate() const {
  if (!(tau == 0 || tau > 0.5) || !std::isfinite(tau))
    throw InputError("lbm tau must be 0 (chosen from the pore space) or a finite number above 0.5");
  require_positive("lbm force", force);
  require_positive("lbm tolerance", tolerance);
  require_positive("lbm flux tolerance", flux_tolerance);
  if (check_every < 2 || check_every % 2 != 0 || max_steps < check_every)
    throw InputError("lbm check_every must be even, at least 2 and at most max_steps");
  for (const Sphere& s : wall_spheres)
    if (!(std::isfinite(s.x) && std::isfinite(s.y) && std::isfinite(s.z) && std::isfinite(s.r) && s.r > 0))
      throw InputError("lbm wall spheres need finite centres and positive finite radii");
}

PermeabilityResult lbm_permeability(const meshing::VoxelImage& image, const LbmOptions& options,
                                    const std::function<void(std::size_t, double)>& progress, const LbmWarmStart* start,
                                    LbmWarmStart* end) {
  options.validate();
  const PoreLattice lattice = pore_lattice(image, options.periodic_sides);
  if (lattice.cells == 0) {
    PermeabilityResult result;
    result.tortuosity = std::numeric_limits<double>::quiet_NaN();
    result.converged = true;
    return result;
  }
  return options.single_precision ? run<float>(image, options, lattice, progress, start, end)
                                  : run<double>(image, options, lattice, progress, start, end);
}

}  // namespace demfem::properties
