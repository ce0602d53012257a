#include "demfem/validation/compare.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>

#include <fmt/format.h>

#include "demfem/common/error.hpp"

namespace demfem::validation {

void PointDisplacements::check(const std::string& model) const {
  if (ids.size() != xyz.size() || ids.size() != u.size())
    throw InputError(fmt::format("{}: {} point ids, {} positions and {} displacement series", model, ids.size(), xyz.size(), u.size()));
  for (std::size_t p = 0; p < u.size(); ++p) {
    if (u[p].size() != strains.size())
      throw InputError(fmt::format("{}: point {} has {} displacements for {} strains", model, ids[p], u[p].size(), strains.size()));
    for (const auto& v : u[p])
      for (double c : v)
        if (!std::isfinite(c)) throw InputError(fmt::format("{}: point {} has a non-finite displacement", model, ids[p]));
  }
}

namespace {

void check_same_layout(const PointDisplacements& dem, const PointDisplacements& fem) {
  dem.check("DEM");
  fem.check("FEM");
  if (dem.ids != fem.ids) throw InputError("DEM and FEM report different control points");
  if (dem.strains.size() != fem.strains.size())
    throw InputError("DEM and FEM report different strain levels");
  for (std::size_t s = 0; s < dem.strains.size(); ++s)
    if (std::abs(dem.strains[s] - fem.strains[s]) > 1e-9 * std::max(1.0, std::abs(fem.strains[s])))
      throw InputError(fmt::format("DEM strain {} differs from FEM strain {}", dem.strains[s], fem.strains[s]));
}

/// Relative RMS of u_z over the strains selected by `use` (strain 0 carries no information).
template <class Use>
double relative_rms_uz(const PointDisplacements& dem, const PointDisplacements& fem, Use use, std::size_t* used) {
  double diff2 = 0, ref2 = 0;
  std::size_t n = 0;
  for (std::size_t s = 0; s < fem.strains.size(); ++s) {
    if (fem.strains[s] <= 0 || !use(fem.strains[s])) continue;
    ++n;
    for (std::size_t p = 0; p < fem.ids.size(); ++p) {
      const double d = dem.u[p][s][2] - fem.u[p][s][2];
      diff2 += d * d;
      ref2 += fem.u[p][s][2] * fem.u[p][s][2];
    }
  }
  if (used) *used = n;
  return ref2 > 0 ? std::sqrt(diff2 / ref2) : 0.0;
}

}  // namespace

Metrics compare(const PointDisplacements& dem, const PointDisplacements& fem, double pre_contact_window_end) {
  check_same_layout(dem, fem);
  Metrics m;
  m.rel_rms_uz = relative_rms_uz(dem, fem, [](double) { return true; }, nullptr);
  const bool windowed = pre_contact_window_end >= 0;
  m.pre_contact_rel_rms_uz = relative_rms_uz(
      dem, fem, [&](double strain) { return !windowed || strain < pre_contact_window_end; }, &m.pre_contact_strains);
  for (std::size_t p = 0; p < fem.ids.size(); ++p)
    for (std::size_t s = 0; s < fem.strains.size(); ++s)
      m.max_abs_uz = std::max(m.max_abs_uz, std::abs(dem.u[p][s][2] - fem.u[p][s][2]));
  return m;
}

nlohmann::json to_json(const Metrics& m) {
  return {{"rel_rms_uz", m.rel_rms_uz},
          {"max_abs_uz", m.max_abs_uz},
          {"pre_contact_rel_rms_uz", m.pre_contact_rel_rms_uz},
          {"pre_contact_strains", m.pre_contact_strains},
          {"contact_onset_strain", m.contact_onset_strain < 0 ? nlohmann::json(nullptr) : nlohmann::json(m.contact_onset_strain)}};
}

void write_displacements_csv(const std::string& path, const PointDisplacements& dem, const PointDisplacements& fem) {
  check_same_layout(dem, fem);
  std::ofstream out(path);
  if (!out) throw InputError(fmt::format("cannot write {}", path));
  out << "point,strain,dem_ux,dem_uy,dem_uz,fem_ux,fem_uy,fem_uz\n";
  for (std::size_t p = 0; p < fem.ids.size(); ++p)
    for (std::size_t s = 0; s < fem.strains.size(); ++s) {
      const auto& d = dem.u[p][s];
      const auto& f = fem.u[p][s];
      out << fmt::format("{},{},{},{},{},{},{},{}\n", fem.ids[p], fem.strains[s], d[0], d[1], d[2], f[0], f[1], f[2]);
    }
  if (!out) throw InputError(fmt::format("cannot write {}", path));
}

nlohmann::json points_json(const PointDisplacements& dem, const PointDisplacements& fem) {
  check_same_layout(dem, fem);
  nlohmann::json points = nlohmann::json::array();
  for (std::size_t p = 0; p < fem.ids.size(); ++p) {
    std::vector<double> dem_uz, fem_uz;
    for (std::size_t s = 0; s < fem.strains.size(); ++s) {
      dem_uz.push_back(dem.u[p][s][2]);
      fem_uz.push_back(fem.u[p][s][2]);
    }
    points.push_back({{"id", fem.ids[p]}, {"xyz", fem.xyz[p]}, {"strain", fem.strains}, {"dem_uz", dem_uz}, {"fem_uz", fem_uz}});
  }
  return points;
}

}  // namespace demfem::validation
