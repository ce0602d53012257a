#include "demfem/properties/descriptors.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

namespace demfem::properties {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool pore(const meshing::VoxelImage& image, std::int64_t i, std::int64_t j, std::int64_t k) { return !image.solid(i, j, k); }

/// Pore voxels in [0, i) x [0, j) x [0, k): the summed-volume table of the pore indicator, (n + 1)^3 entries.
class PoreCounts {
 public:
  explicit PoreCounts(const meshing::VoxelImage& image)
      : nx_(image.nx() + 1), ny_(image.ny() + 1), table_(std::size_t(nx_ * ny_ * (image.nz() + 1)), 0) {
    for (std::int64_t k = 1; k <= image.nz(); ++k)
      for (std::int64_t j = 1; j <= image.ny(); ++j)
        for (std::int64_t i = 1; i <= image.nx(); ++i)
          at(i, j, k) = std::int64_t(pore(image, i - 1, j - 1, k - 1)) + at(i - 1, j, k) + at(i, j - 1, k) + at(i, j, k - 1) -
                        at(i - 1, j - 1, k) - at(i - 1, j, k - 1) - at(i, j - 1, k - 1) + at(i - 1, j - 1, k - 1);
  }
  /// Pore voxels in the box [i0, i1) x [j0, j1) x [k0, k1).
  std::int64_t box(std::int64_t i0, std::int64_t j0, std::int64_t k0, std::int64_t i1, std::int64_t j1, std::int64_t k1) const {
    return at(i1, j1, k1) - at(i0, j1, k1) - at(i1, j0, k1) - at(i1, j1, k0) + at(i0, j0, k1) + at(i0, j1, k0) +
           at(i1, j0, k0) - at(i0, j0, k0);
  }

 private:
  std::int64_t& at(std::int64_t i, std::int64_t j, std::int64_t k) { return table_[std::size_t(i + nx_ * (j + ny_ * k))]; }
  std::int64_t at(std::int64_t i, std::int64_t j, std::int64_t k) const { return table_[std::size_t(i + nx_ * (j + ny_ * k))]; }
  std::int64_t nx_, ny_;
  std::vector<std::int64_t> table_;
};

/// The least-squares slope of y against x.
double slope(const std::vector<double>& x, const std::vector<double>& y) {
  const double n = double(x.size());
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t k = 0; k < x.size(); ++k) sx += x[k], sy += y[k], sxx += x[k] * x[k], sxy += x[k] * y[k];
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

}  // namespace

double porosity(const meshing::VoxelImage& image) { return double(image.size() - image.count_solid()) / double(image.size()); }

double specific_surface_area(const meshing::VoxelImage& image) {
  std::size_t faces = 0;
  for (std::int64_t k = 0; k < image.nz(); ++k)
    for (std::int64_t j = 0; j < image.ny(); ++j)
      for (std::int64_t i = 0; i < image.nx(); ++i) {
        const bool p = pore(image, i, j, k);
        if (i + 1 < image.nx()) faces += p != pore(image, i + 1, j, k);
        if (j + 1 < image.ny()) faces += p != pore(image, i, j + 1, k);
        if (k + 1 < image.nz()) faces += p != pore(image, i, j, k + 1);
      }
  return double(faces) / double(image.size());
}

std::vector<double> two_point_correlation(const meshing::VoxelImage& image, std::size_t r_max) {
  std::vector<double> s2(r_max + 1, 0.0);
  for (std::size_t r = 0; r <= r_max; ++r) {
    const auto step = std::int64_t(r);
    double sum = 0;
    int axes = 0;
    for (int a = 0; a < 3; ++a) {
      if (step >= image.dims[a]) continue;
      std::array<std::int64_t, 3> end = image.dims;
      end[a] -= step;
      std::size_t pairs = 0, both = 0;
      for (std::int64_t k = 0; k < end[2]; ++k)
        for (std::int64_t j = 0; j < end[1]; ++j)
          for (std::int64_t i = 0; i < end[0]; ++i) {
            std::array<std::int64_t, 3> q{i, j, k};
            q[a] += step;
            ++pairs;
            both += pore(image, i, j, k) && pore(image, q[0], q[1], q[2]);
          }
      sum += double(both) / double(pairs);
      ++axes;
    }
    s2[r] = axes > 0 ? sum / axes : kNaN;
  }
  return s2;
}

CharacteristicLengths characteristic_lengths(const std::vector<double>& s2) {
  CharacteristicLengths l;
  if (s2.empty()) return {kNaN, kNaN, 0};
  const double phi2 = s2[0] * s2[0];
  const auto f = [&](std::size_t r) { return s2[r] - phi2; };
  if (!(f(0) > 0)) return {0, 0, 0};  // one phase only: no correlation to integrate
  double first = 0, second = 0;
  std::size_t r = 0;
  for (; r + 1 < s2.size(); ++r) {
    if (f(r + 1) > 0) {  // trapezoids of f and of f r over [r, r + 1]
      first += 0.5 * (f(r) + f(r + 1));
      second += 0.5 * (f(r) * double(r) + f(r + 1) * double(r + 1));
      continue;
    }
    // f falls to zero inside [r, r + 1]: at r + t, linearly; the triangle of f, and of f r, up to there.
    const double t = f(r) / (f(r) - f(r + 1));
    first += 0.5 * f(r) * t;
    second += f(r) * (double(r) * t / 2 + t * t / 6);
    ++r;
    break;
  }
  l.first = first;
  l.second = std::sqrt(std::max(0.0, second));
  l.zero_crossing = r;
  return l;
}

Lacunarity lacunarity(const meshing::VoxelImage& image, std::size_t box) { return lacunarity(image, std::vector<std::size_t>{box}).front(); }

std::vector<Lacunarity> lacunarity(const meshing::VoxelImage& image, const std::vector<std::size_t>& boxes) {
  const PoreCounts counts(image);
  const double phi = porosity(image);
  std::vector<Lacunarity> out;
  for (const std::size_t box : boxes) {
    const auto r = std::int64_t(box);
    if (r < 1 || r > image.nx() || r > image.ny() || r > image.nz()) {
      out.push_back({box, kNaN, kNaN});
      continue;
    }
    double sum = 0, sum2 = 0, positions = 0;
    for (std::int64_t k = 0; k + r <= image.nz(); ++k)
      for (std::int64_t j = 0; j + r <= image.ny(); ++j)
        for (std::int64_t i = 0; i + r <= image.nx(); ++i) {
          const double m = double(counts.box(i, j, k, i + r, j + r, k + r));
          sum += m, sum2 += m * m, positions += 1;
        }
    const double mean = sum / positions, mean2 = sum2 / positions;
    Lacunarity l{box, mean > 0 ? mean2 / (mean * mean) : kNaN, kNaN};
    if (phi > 0 && phi < 1) l.normalised = (l.value - 1.0) * phi / (1.0 - phi);
    out.push_back(l);
  }
  return out;
}

std::vector<std::size_t> box_counting_sides(std::int64_t smallest) {
  std::vector<std::size_t> sides;
  if (smallest >= 10) {
    for (int s = 0; s < 10; ++s) {
      const double e = 1.0 + (std::log10(double(smallest)) - 1.0) * s / 9.0;
      const auto side = s == 9 ? std::size_t(smallest) : std::size_t(std::floor(std::pow(10.0, e) + 1e-9));
      if (sides.empty() || sides.back() != side) sides.push_back(side);
    }
  } else {
    for (std::size_t side = 1; side <= std::size_t(smallest); side *= 2) sides.push_back(side);
  }
  return sides;
}

FractalDimension fractal_dimension(const meshing::VoxelImage& image, std::vector<std::size_t> sides) {
  FractalDimension out;
  if (sides.empty()) sides = box_counting_sides(std::min({image.nx(), image.ny(), image.nz()}));
  const PoreCounts counts(image);
  std::vector<double> log_inverse_side, log_boxes;
  for (const std::size_t side : sides) {
    const auto s = std::int64_t(side);
    std::size_t mixed = 0;
    for (std::int64_t k = 0; k < image.nz(); k += s)
      for (std::int64_t j = 0; j < image.ny(); j += s)
        for (std::int64_t i = 0; i < image.nx(); i += s) {
          const std::int64_t i1 = std::min(i + s, image.nx()), j1 = std::min(j + s, image.ny()), k1 = std::min(k + s, image.nz());
          const std::int64_t pores = counts.box(i, j, k, i1, j1, k1);
          mixed += pores > 0 && pores < (i1 - i) * (j1 - j) * (k1 - k);
        }
    out.sides.push_back(side);
    out.boxes.push_back(mixed);
    if (mixed > 0) log_inverse_side.push_back(-std::log(double(side))), log_boxes.push_back(std::log(double(mixed)));
  }
  out.value = log_boxes.size() >= 2 ? slope(log_inverse_side, log_boxes) : kNaN;
  return out;
}

std::vector<std::uint8_t> wet_from_face(const meshing::VoxelImage& image, std::int64_t face, bool periodic_sides) {
  std::vector<std::uint8_t> wet(image.size(), 0);
  std::vector<std::size_t> front;
  for (std::int64_t k = 0; k < image.nz(); ++k)
    for (std::int64_t j = 0; j < image.ny(); ++j)
      if (pore(image, face, j, k)) wet[image.index(face, j, k)] = 1, front.push_back(image.index(face, j, k));
  while (!front.empty()) {  // flood through face neighbours
    const std::size_t v = front.back();
    front.pop_back();
    const std::int64_t i = std::int64_t(v) % image.nx(), j = (std::int64_t(v) / image.nx()) % image.ny(),
                       k = std::int64_t(v) / (image.nx() * image.ny());
    const std::array<std::array<std::int64_t, 3>, 6> neighbours{
        {{i - 1, j, k}, {i + 1, j, k}, {i, j - 1, k}, {i, j + 1, k}, {i, j, k - 1}, {i, j, k + 1}}};
    for (auto [a, b, c] : neighbours) {
      if (periodic_sides) b = (b + image.ny()) % image.ny(), c = (c + image.nz()) % image.nz();
      if (a < 0 || b < 0 || c < 0 || a >= image.nx() || b >= image.ny() || c >= image.nz()) continue;
      const std::size_t n = image.index(a, b, c);
      if (wet[n] || !pore(image, a, b, c)) continue;
      wet[n] = 1;
      front.push_back(n);
    }
  }
  return wet;
}

Succolarity succolarity(const meshing::VoxelImage& image, std::size_t box) {
  Succolarity out;
  out.box = box;
  const std::vector<std::uint8_t> wet = wet_from_face(image, 0);
  const auto wet_count = std::size_t(std::count(wet.begin(), wet.end(), std::uint8_t{1}));
  out.wet_porosity = double(wet_count) / double(image.size());
  const auto s = std::int64_t(box);
  double weighted = 0, pressure = 0;
  for (std::int64_t k = 0; s > 0 && k + s <= image.nz(); k += s)
    for (std::int64_t j = 0; j + s <= image.ny(); j += s)
      for (std::int64_t i = 0; i + s <= image.nx(); i += s) {
        std::size_t wet_in_box = 0;
        for (std::int64_t c = k; c < k + s; ++c)
          for (std::int64_t b = j; b < j + s; ++b)
            for (std::int64_t a = i; a < i + s; ++a) wet_in_box += wet[image.index(a, b, c)];
        const double depth = double(i) + 0.5 * double(s);
        weighted += double(wet_in_box) / double(s * s * s) * depth;
        pressure += depth;
      }
  out.value = pressure > 0 ? weighted / pressure : kNaN;
  return out;
}

}  // namespace demfem::properties
