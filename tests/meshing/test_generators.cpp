// The validation lattices: one connected solid, the paper's control points in solid and on the
// parts the paper names, and the designed gaps with their predicted contact strains.
#include <cmath>
#include <queue>

#include <gtest/gtest.h>

#include "demfem/common/error.hpp"
#include "demfem/meshing/generators.hpp"

using namespace demfem;
using namespace demfem::meshing;

namespace {

/// Number of face-connected (6-neighbour) solid components, by breadth-first search.
int count_components(const VoxelImage& image) {
  std::vector<int> label(image.size(), 0);
  int components = 0;
  const std::int64_t n[3] = {image.nx(), image.ny(), image.nz()};
  for (std::size_t seed = 0; seed < image.size(); ++seed) {
    if (!image.data[seed] || label[seed]) continue;
    ++components;
    std::queue<std::size_t> queue;
    queue.push(seed);
    label[seed] = components;
    while (!queue.empty()) {
      const std::size_t v = queue.front();
      queue.pop();
      const std::int64_t c[3] = {std::int64_t(v) % n[0], (std::int64_t(v) / n[0]) % n[1], std::int64_t(v) / (n[0] * n[1])};
      for (int axis = 0; axis < 3; ++axis)
        for (int step : {-1, 1}) {
          std::int64_t d[3] = {c[0], c[1], c[2]};
          d[axis] += step;
          if (d[axis] < 0 || d[axis] >= n[axis]) continue;
          const std::size_t w = image.index(d[0], d[1], d[2]);
          if (image.data[w] && !label[w]) {
            label[w] = components;
            queue.push(w);
          }
        }
    }
  }
  return components;
}

bool face_has_solid(const VoxelImage& image, std::int64_t k) {
  for (std::int64_t j = 0; j < image.ny(); ++j)
    for (std::int64_t i = 0; i < image.nx(); ++i)
      if (image.solid(i, j, k)) return true;
  return false;
}

/// Index of the lattice sphere containing the centre of the voxel holding point p, or -1.
int site_holding(const std::vector<Sphere>& sites, double x, double y, double z) {
  const double cx = std::floor(x) + 0.5, cy = std::floor(y) + 0.5, cz = std::floor(z) + 0.5;
  for (std::size_t s = 0; s < sites.size(); ++s) {
    const double dx = cx - sites[s].x, dy = cy - sites[s].y, dz = cz - sites[s].z;
    if (dx * dx + dy * dy + dz * dz <= sites[s].r * sites[s].r) return int(s);
  }
  return -1;
}

const SitePair& pair_of(const std::vector<SitePair>& pairs, const std::string& kind) {
  for (const SitePair& p : pairs)
    if (p.kind == kind) return p;
  throw std::runtime_error("no pair " + kind);
}

}  // namespace

TEST(Generators, FccIsOneBodyWithThePaperPointsOnTheNamedSpheres) {
  const auto sites = fcc_sites(100);
  const auto kinds = fcc_site_kinds(100);
  const VoxelImage image = rasterize_lattice(sites, 100);
  EXPECT_EQ(count_components(image), 1);
  EXPECT_TRUE(face_has_solid(image, 0));
  EXPECT_TRUE(face_has_solid(image, 99));
  // Paper §4.1: P1 and P3 on the top half sphere, P2 and P4 on the left/right half spheres.
  const int p1 = site_holding(sites, 28, 50, 82), p2 = site_holding(sites, 21, 50, 82);
  const int p3 = site_holding(sites, 70, 50, 81), p4 = site_holding(sites, 77, 50, 65);
  ASSERT_GE(p1, 0);
  ASSERT_GE(p2, 0);
  ASSERT_GE(p3, 0);
  ASSERT_GE(p4, 0);
  EXPECT_EQ(kinds[p1], "T");
  EXPECT_EQ(kinds[p3], "T");
  EXPECT_EQ(kinds[p2], "S");
  EXPECT_EQ(kinds[p4], "S");
  EXPECT_LT(sites[p2].x, 50);  // left
  EXPECT_GT(sites[p4].x, 50);  // right
}

TEST(Generators, FccGapsAndNecksAreAsDesigned) {
  const auto pairs = lattice_pairs(fcc_sites(100), fcc_site_kinds(100));
  EXPECT_LT(pair_of(pairs, "C-T").surface_gap, 0);  // necks on the load path
  EXPECT_LT(pair_of(pairs, "C-S").surface_gap, 0);
  const SitePair& ts = pair_of(pairs, "S-T");
  EXPECT_NEAR(ts.surface_gap, 100 / std::sqrt(2.0) - 68, 1e-9);
  // |(50, 0, 50(1-e))| = 68  <=>  e = 1 - sqrt(68^2 - 50^2) / 50.
  EXPECT_NEAR(ts.affine_contact_strain, 1 - std::sqrt(68.0 * 68.0 - 2500.0) / 50.0, 1e-12);
  EXPECT_NEAR(ts.affine_contact_strain, 0.0783, 5e-5);  // the value documented in cases/fcc.toml
  EXPECT_NEAR(pair_of(pairs, "C-C").affine_contact_strain, 0.10, 1e-12);
}

TEST(Generators, BccIsOneBodyAndCornersMeetAtFourPercent) {
  const auto sites = bcc_sites(100);
  const VoxelImage image = rasterize_lattice(sites, 100);
  EXPECT_EQ(count_components(image), 1);
  const auto pairs = lattice_pairs(sites, bcc_site_kinds(100));
  EXPECT_LT(pair_of(pairs, "C-M").surface_gap, 0);
  EXPECT_NEAR(pair_of(pairs, "C-C").surface_gap, 4.0, 1e-9);
  EXPECT_NEAR(pair_of(pairs, "C-C").affine_contact_strain, 0.04, 1e-12);
  const auto kinds = bcc_site_kinds(100);
  for (auto p : {std::array<double, 3>{5, 5, 57}, {5, 5, 43}, {95, 95, 57}, {95, 95, 43}}) {
    const int s = site_holding(sites, p[0], p[1], p[2]);
    ASSERT_GE(s, 0);
    EXPECT_EQ(kinds[s], "C");
    EXPECT_EQ(sites[s].z > 50, p[2] > 50);  // above the gap on a top corner, below on a bottom one
  }
}

TEST(Generators, ScaleWithSizeAndRejectBadRadii) {
  const VoxelImage small = rasterize_lattice(fcc_sites(40), 40);
  EXPECT_EQ(count_components(small), 1);
  const VoxelImage big = rasterize_lattice(fcc_sites(100), 100);
  EXPECT_NEAR(small.porosity(), big.porosity(), 0.01);
  EXPECT_THROW(fcc_sites(100, FccRadii{1.2, 0.3, 0.4}), InputError);
  EXPECT_THROW(bcc_sites(100, BccRadii{std::nan(""), 0.4}), InputError);
  EXPECT_THROW(bcc_sites(2), InputError);
}
