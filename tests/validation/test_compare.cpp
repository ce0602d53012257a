// The comparison metrics on hand-made displacements whose answers are known exactly.
#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "demfem/common/error.hpp"
#include "demfem/validation/compare.hpp"
#include "support/scratch_dir.hpp"

using namespace demfem;
using namespace demfem::validation;

namespace {

/// Two points, strains 0, 0.01, 0.02, 0.03; u_z = -scale * strain * 100 (plus an offset per point).
PointDisplacements series(double scale, double kink_after = 1.0) {
  PointDisplacements d;
  d.ids = {"P1", "P2"};
  d.xyz = {{1, 2, 3}, {4, 5, 6}};
  d.strains = {0, 0.01, 0.02, 0.03};
  for (int p = 0; p < 2; ++p) {
    std::vector<std::array<double, 3>> u;
    for (double s : d.strains) {
      const double factor = s > kink_after ? 2.0 : 1.0;
      u.push_back({0.1 * s, 0.0, -scale * factor * s * 100 * (p + 1)});
    }
    d.u.push_back(u);
  }
  return d;
}

}  // namespace

TEST(Compare, IdenticalModelsAgreeExactly) {
  const Metrics m = compare(series(1.0), series(1.0), -1);
  EXPECT_EQ(m.rel_rms_uz, 0.0);
  EXPECT_EQ(m.max_abs_uz, 0.0);
  EXPECT_EQ(m.pre_contact_rel_rms_uz, 0.0);
  EXPECT_EQ(m.pre_contact_strains, 3u);
}

TEST(Compare, UniformScaleErrorIsTheRelativeRms) {
  const Metrics m = compare(series(1.1), series(1.0), -1);
  EXPECT_NEAR(m.rel_rms_uz, 0.1, 1e-12);
  EXPECT_NEAR(m.max_abs_uz, 0.1 * 0.03 * 100 * 2, 1e-12);
}

TEST(Compare, PreContactFigureIgnoresStrainsFromTheOnsetOn) {
  // The DEM stiffens after 0.015 (contact): only strains 0.01 enter the pre-contact figure.
  const Metrics m = compare(series(1.0, 0.015), series(1.0), 0.015);
  EXPECT_EQ(m.pre_contact_strains, 1u);
  EXPECT_EQ(m.pre_contact_rel_rms_uz, 0.0);
  EXPECT_GT(m.rel_rms_uz, 0.5);
}

TEST(Compare, MismatchedModelsAreRefused) {
  PointDisplacements other = series(1.0);
  other.ids[1] = "P9";
  EXPECT_THROW(compare(series(1.0), other, -1), InputError);
  PointDisplacements short_series = series(1.0);
  short_series.u[0].pop_back();
  EXPECT_THROW(compare(short_series, series(1.0), -1), InputError);
  PointDisplacements nan = series(1.0);
  nan.u[1][2][2] = std::nan("");
  EXPECT_THROW(compare(nan, series(1.0), -1), InputError);
}

TEST(Compare, CsvAndSummaryPointsCarryTheSameNumbers) {
  const PointDisplacements dem = series(1.05), fem = series(1.0);
  const std::string path = (demfem::testing::scratch_dir() / "displacements.csv").string();
  write_displacements_csv(path, dem, fem);
  const nlohmann::json points = points_json(dem, fem);
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "point,strain,dem_ux,dem_uy,dem_uz,fem_ux,fem_uy,fem_uz");
  std::size_t rows = 0;
  while (std::getline(in, line)) {
    const std::size_t p = rows / 4, s = rows % 4;
    double values[7];
    std::string id = line.substr(0, line.find(','));
    std::sscanf(line.c_str() + id.size() + 1, "%lf,%lf,%lf,%lf,%lf,%lf,%lf", &values[0], &values[1], &values[2], &values[3],
                &values[4], &values[5], &values[6]);
    EXPECT_EQ(id, points[p]["id"].get<std::string>());
    EXPECT_EQ(values[0], points[p]["strain"][s].get<double>());
    EXPECT_EQ(values[3], points[p]["dem_uz"][s].get<double>());
    EXPECT_EQ(values[6], points[p]["fem_uz"][s].get<double>());
    ++rows;
  }
  EXPECT_EQ(rows, 8u);
}
