#include "demfem/meshing/distance_map.hpp"

#include <cmath>

namespace demfem::meshing {
namespace {

// One 1-D squared distance transform of f along a line, in place (Felzenszwalb & Huttenlocher,
// "Distance Transforms of Sampled Functions", Theory of Computing 8, 2012, Algorithm 1).
// Values use int64 so that kInfinity + d^2 cannot overflow. With void_outside, virtual void
// samples at positions -1 and n are included (the image box is surrounded by void).
constexpr std::int64_t kInfinity = std::int64_t(1) << 50;

struct LineWorkspace {
  std::vector<std::int64_t> f, d;
  std::vector<std::int64_t> v;   // positions of the parabolas of the lower envelope
  std::vector<double> z;         // boundaries between them
};

void transform_line(LineWorkspace& w, std::int64_t n, bool void_outside) {
  // Build the sample list: optional sentinel at -1, the n samples, optional sentinel at n.
  const std::int64_t first = void_outside ? -1 : 0;
  const std::int64_t last = void_outside ? n : n - 1;
  auto value = [&](std::int64_t q) -> std::int64_t { return (q < 0 || q >= n) ? 0 : w.f[q]; };
  // Every entry is written before it is read, so the workspace is only grown, never cleared: clearing it
  // for each of the 3 n^2 lines was 12 % of `demfem spheres` on the 100^3 Berea.
  w.v.resize(static_cast<std::size_t>(last - first + 1));
  w.z.resize(static_cast<std::size_t>(last - first + 2));
  std::int64_t k = -1;
  for (std::int64_t q = first; q <= last; ++q) {
    const std::int64_t fq = value(q);
    if (fq >= kInfinity) continue;  // an infinite parabola never enters the envelope
    double s = 0;
    while (k >= 0) {
      const std::int64_t p = w.v[k];
      s = (double(fq + q * q) - double(value(p) + p * p)) / (2.0 * double(q - p));
      if (s > w.z[k]) break;
      --k;
    }
    ++k;
    w.v[k] = q;
    w.z[k] = k == 0 ? -HUGE_VAL : s;
    w.z[k + 1] = HUGE_VAL;
  }
  if (k < 0) {  // no finite sample on this line
    for (std::int64_t q = 0; q < n; ++q) w.d[q] = kInfinity;
    return;
  }
  std::int64_t j = 0;
  for (std::int64_t q = 0; q < n; ++q) {
    while (w.z[j + 1] < double(q)) ++j;
    const std::int64_t p = w.v[j];
    w.d[q] = (q - p) * (q - p) + value(p);
  }
}

}  // namespace

std::uint32_t integer_sqrt(std::uint64_t n) {
  auto r = static_cast<std::uint64_t>(std::sqrt(static_cast<double>(n)));
  while (r * r > n) --r;
  while ((r + 1) * (r + 1) <= n) ++r;
  return static_cast<std::uint32_t>(r);
}

std::vector<std::uint32_t> squared_distance_map(const VoxelImage& image, OutsideIs outside) {
  const std::int64_t nx = image.nx(), ny = image.ny(), nz = image.nz();
  const bool void_outside = outside == OutsideIs::kVoid;
  // The map is built in place in its 32-bit result; each line is transformed in 64 bits (kInfinity + d^2).
  std::vector<std::uint32_t> dist(image.data.begin(), image.data.end());
  for (std::uint32_t& d : dist) d = d ? kNoVoid : 0;

  // Pass along each axis; lines of one pass are independent, so they run in parallel and the
  // result does not depend on the thread count.
  const std::int64_t n_axis[3] = {nx, ny, nz};
  const std::int64_t stride[3] = {1, nx, nx * ny};
  for (int axis = 0; axis < 3; ++axis) {
    const std::int64_t n = n_axis[axis];
    const std::int64_t step = stride[axis];
    const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
    const std::int64_t lines = n_axis[a1] * n_axis[a2];
#pragma omp parallel
    {
      LineWorkspace w;
      w.f.resize(n);
      w.d.resize(n);
#pragma omp for schedule(static)
      for (std::int64_t line = 0; line < lines; ++line) {
        const std::int64_t c1 = line % n_axis[a1], c2 = line / n_axis[a1];
        const std::int64_t base = c1 * stride[a1] + c2 * stride[a2];
        for (std::int64_t q = 0; q < n; ++q) {
          const std::uint32_t d = dist[base + q * step];
          w.f[q] = d == kNoVoid ? kInfinity : std::int64_t(d);
        }
        transform_line(w, n, void_outside);
        for (std::int64_t q = 0; q < n; ++q) dist[base + q * step] = w.d[q] >= kInfinity ? kNoVoid : std::uint32_t(w.d[q]);
      }
    }
  }
  return dist;
}

}  // namespace demfem::meshing
