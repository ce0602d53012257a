#include "demfem/properties/permeability.hpp"

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "demfem/common/error.hpp"
#include "demfem/properties/descriptors.hpp"

namespace demfem::properties {
namespace {

constexpr int kQ = 19;
// D3Q19: rest, the 6 faces, the 12 edges; kOpposite[i] is the direction -c_i.
constexpr std::array<std::array<int, 3>, kQ> kVelocity{{{0, 0, 0},  {1, 0, 0},  {-1, 0, 0}, {0, 1, 0},  {0, -1, 0},
                                                        {0, 0, 1},  {0, 0, -1}, {1, 1, 0},  {-1, -1, 0}, {1, -1, 0},
                                                        {-1, 1, 0}, {1, 0, 1},  {-1, 0, -1}, {1, 0, -1}, {-1, 0, 1},
                                                        {0, 1, 1},  {0, -1, -1}, {0, 1, -1}, {0, -1, 1}}};
constexpr std::array<int, kQ> kOpposite{0, 2, 1, 4, 3, 6, 5, 8, 7, 10, 9, 12, 11, 14, 13, 16, 15, 18, 17};
constexpr std::array<double, kQ> kWeight{1.0 / 3,  1.0 / 18, 1.0 / 18, 1.0 / 18, 1.0 / 18, 1.0 / 18, 1.0 / 18,
                                         1.0 / 36, 1.0 / 36, 1.0 / 36, 1.0 / 36, 1.0 / 36, 1.0 / 36, 1.0 / 36,
                                         1.0 / 36, 1.0 / 36, 1.0 / 36, 1.0 / 36, 1.0 / 36};
constexpr double kMagic = 3.0 / 16;  // Lambda = (tau+ - 1/2)(tau- - 1/2): halfway bounce-back walls sit exactly midway

}  // namespace

void LbmOptions::validate() const {
  if (!(tau > 0.5) || !std::isfinite(tau)) throw InputError("lbm tau must be a finite number above 0.5");
  require_positive("lbm force", force);
  require_positive("lbm tolerance", tolerance);
  if (check_every < 1 || max_steps < check_every) throw InputError("lbm check_every must be at least 1 and at most max_steps");
}

PermeabilityResult lbm_permeability(const meshing::VoxelImage& image, const LbmOptions& options,
                                    const std::function<void(std::size_t, double)>& progress) {
  options.validate();
  PermeabilityResult result;
  const std::int64_t nx = image.nx(), ny = image.ny(), nz = image.nz();
  // Only the pore space that joins both x faces carries flow; pockets and dead clusters are left out (they add no
  // flux and slow the convergence).
  const std::vector<std::uint8_t> inlet = wet_from_face(image, 0), outlet = wet_from_face(image, nx - 1);
  std::vector<std::int32_t> cell_of(image.size(), -1);
  std::vector<std::int64_t> slice_of;  // x of each cell
  std::int32_t cells = 0;
  for (std::size_t v = 0; v < image.size(); ++v)
    if (inlet[v] && outlet[v]) cell_of[v] = cells++, slice_of.push_back(std::int64_t(v) % nx);
  result.percolating_porosity = double(cells) / double(image.size());
  if (cells == 0) {
    result.tortuosity = std::numeric_limits<double>::quiet_NaN();
    result.converged = true;
    return result;
  }
  // Pull neighbours: source[i][c] is the cell whose population streams into c along c_i, or -1 where that is
  // solid or beyond a side face (halfway bounce-back); x is periodic.
  const auto n = std::size_t(cells);
  std::vector<std::int32_t> source(kQ * n, -1);
  for (std::int64_t k = 0; k < nz; ++k)
    for (std::int64_t j = 0; j < ny; ++j)
      for (std::int64_t i = 0; i < nx; ++i) {
        const std::int32_t c = cell_of[image.index(i, j, k)];
        if (c < 0) continue;
        for (int d = 0; d < kQ; ++d) {
          const std::int64_t a = ((i - kVelocity[d][0]) % nx + nx) % nx, b = j - kVelocity[d][1], e = k - kVelocity[d][2];
          if (b < 0 || e < 0 || b >= ny || e >= nz) continue;
          source[std::size_t(d) * n + std::size_t(c)] = cell_of[image.index(a, b, e)];
        }
      }

  const double omega_plus = 1.0 / options.tau;
  const double omega_minus = 1.0 / (0.5 + kMagic / (options.tau - 0.5));
  const double nu = (options.tau - 0.5) / 3.0, g = options.force;
  std::vector<double> f(kQ * n), next(kQ * n), ux(n), speed(n);
  for (int d = 0; d < kQ; ++d)
    for (std::size_t c = 0; c < n; ++c) f[std::size_t(d) * n + c] = kWeight[d];

  const auto step = [&](bool measure) {
    const auto count = std::int64_t(n);
#pragma omp parallel for schedule(static)
    for (std::int64_t cc = 0; cc < count; ++cc) {
      const auto c = std::size_t(cc);
      double in[kQ];
      for (int d = 0; d < kQ; ++d) {
        const std::int32_t s = source[std::size_t(d) * n + c];
        in[d] = s >= 0 ? f[std::size_t(d) * n + std::size_t(s)] : f[std::size_t(kOpposite[d]) * n + c];
      }
      double rho = 0, jx = 0, jy = 0, jz = 0;
      for (int d = 0; d < kQ; ++d) {
        rho += in[d];
        jx += kVelocity[d][0] * in[d], jy += kVelocity[d][1] * in[d], jz += kVelocity[d][2] * in[d];
      }
      // The velocity with the half-force shift (second-order forcing).
      const double u[3] = {(jx + 0.5 * g) / rho, jy / rho, jz / rho};
      const double u2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
      if (measure) ux[c] = u[0], speed[c] = std::sqrt(u2);
      double eq[kQ];
      for (int d = 0; d < kQ; ++d) {
        const double cu = kVelocity[d][0] * u[0] + kVelocity[d][1] * u[1] + kVelocity[d][2] * u[2];
        eq[d] = kWeight[d] * rho * (1.0 + 3.0 * cu + 4.5 * cu * cu - 1.5 * u2);
      }
      for (int d = 0; d < kQ; ++d) {
        const int o = kOpposite[d];
        const double plus = 0.5 * (in[d] + in[o]) - 0.5 * (eq[d] + eq[o]);
        const double minus = 0.5 * (in[d] - in[o]) - 0.5 * (eq[d] - eq[o]);
        const double source_term = (1.0 - 0.5 * omega_minus) * 3.0 * kWeight[d] * kVelocity[d][0] * g;
        next[std::size_t(d) * n + c] = in[d] - omega_plus * plus - omega_minus * minus + source_term;
      }
    }
    f.swap(next);
  };

  double previous = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t s = 1; s <= options.max_steps; ++s) {
    const bool check = s % options.check_every == 0;
    step(check);
    result.steps = s;
    if (!check) continue;
    // Sums in cell order (not in the threads' order), so k does not depend on the thread count.
    double flux = 0, magnitude = 0;
    std::vector<double> slice_flux(std::size_t(nx), 0.0);
    for (std::size_t c = 0; c < n; ++c) flux += ux[c], magnitude += speed[c], slice_flux[std::size_t(slice_of[c])] += ux[c];
    result.permeability = nu * flux / double(image.size()) / g;
    result.tortuosity = magnitude / flux;
    const double mean_slice = flux / double(nx);
    result.flux_nonuniformity = 0;
    for (double q : slice_flux) result.flux_nonuniformity = std::max(result.flux_nonuniformity, std::abs(q - mean_slice) / mean_slice);
    result.relative_change = std::abs(result.permeability - previous) / std::abs(result.permeability);
    previous = result.permeability;
    if (progress) progress(s, result.permeability);
    if (result.relative_change < options.tolerance) {
      result.converged = true;
      break;
    }
  }
  return result;
}

}  // namespace demfem::properties
