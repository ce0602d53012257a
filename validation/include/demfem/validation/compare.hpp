#pragma once
// DEM against FEM at the control points (DESIGN.md §6, issue 5): per point and strain the
// displacement of both models, the discrepancy metrics of summary.json, and displacements.csv.
#include <array>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace demfem::validation {

/// Displacements of one model at the control points: u[point][strain] (voxel units).
struct PointDisplacements {
  std::vector<std::string> ids;
  std::vector<std::array<double, 3>> xyz;
  std::vector<double> strains;
  std::vector<std::vector<std::array<double, 3>>> u;

  /// InputError unless every point has one displacement per strain and all values are finite.
  void check(const std::string& model) const;
};

struct Metrics {
  /// sqrt(sum (u_z^DEM - u_z^FEM)^2 / sum (u_z^FEM)^2) over every point and strain > 0.
  double rel_rms_uz = 0;
  /// max |u_z^DEM - u_z^FEM| over every point and strain (voxels).
  double max_abs_uz = 0;
  /// rel_rms_uz over the strains of the pre-contact window (strain < its end); equals rel_rms_uz when the
  /// window has no end.
  double pre_contact_rel_rms_uz = 0;
  /// First strain at which the DEM closes a pore (a pore-closing contact; negative: none in the run), set by the
  /// caller for the report.
  double contact_onset_strain = -1;
  /// Strains that entered the pre-contact figure.
  std::size_t pre_contact_strains = 0;
};

/// Compares the two models over every strain and over the pre-contact window, the strains below
/// pre_contact_window_end (negative: no end); InputError if their points or strains differ.
Metrics compare(const PointDisplacements& dem, const PointDisplacements& fem, double pre_contact_window_end);

nlohmann::json to_json(const Metrics& metrics);

/// displacements.csv: point,strain,dem_ux,dem_uy,dem_uz,fem_ux,fem_uy,fem_uz (one row per point and strain).
void write_displacements_csv(const std::string& path, const PointDisplacements& dem, const PointDisplacements& fem);

/// The `points` array of summary.json: [{id, xyz, strain[], dem_uz[], fem_uz[]}].
nlohmann::json points_json(const PointDisplacements& dem, const PointDisplacements& fem);

}  // namespace demfem::validation
