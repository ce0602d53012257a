#pragma once
// `validate CASE`: both models from the same cleaned voxel solid, loaded the same way, compared at
// the control points (DESIGN.md §1, §6; issue 5). Collective over MPI: rank 0 builds the image,
// the sphere model, the DEM run and the mesh; every rank takes part in the FEM solve.
#include <string>
#include <vector>

namespace demfem::validation {

struct ValidateOptions {
  std::string case_path;
  std::string out_dir;
  bool quick = false;
  std::vector<std::string> overrides;  // --set key=value, applied to the case document
  int threads = 0;                     // OpenMP threads for the DEM and the sphere model; 0 = default
  bool split = false;                  // the sphere-union FEM split even when the case passes (it always runs when not)
};

/// Runs one case; returns kExitOk when every tolerance of the case holds, kExitOutsideTolerance
/// otherwise, kExitNotJudged when the FEM reference did not converge within [reference_check]'s budget.
/// InputError / RunError propagate (the program maps them to exit codes 2 / 3).
int validate_case(const ValidateOptions& options);

/// `validate CASE --sweep` (issue 5, "Speed against accuracy"): the DEM at every sphere model and the FEM
/// at every mesh scale and degree of the case's [sweep], each judged against the finest FEM (the
/// reference); writes sweep.csv, sweep.json and pareto.png (discrepancy against wall time, the cheapest
/// model meeting the tolerance marked). Returns kExitOk, or kExitNotJudged when the reference's own error
/// (the two finest meshes) is above a tenth of the tolerance.
int validate_sweep(const ValidateOptions& options);

/// `validate CASE --crops` (issue 13 item 5): the case's [crops] (count cubes of edge size at seeded random
/// origins in its image), each validated as a case of its own in OUT/crop_NN; writes crops.csv and crops.json
/// (median, 90th percentile and worst of the discrepancy, each crop's diagnosis). A crop that is not a sample
/// (no solid joins its plates) is reported and skipped. Returns kExitRunFailed if a crop failed to run, else the
/// largest status of the crops that ran (0, 1 or 4).
int validate_crops(const ValidateOptions& options);

/// `validate CASE --stability` (stability.cpp): the case's [stability] knobs from their safe ends towards failure;
/// writes stability.csv, stability.json and stability.png. Returns kExitOk when every setting of the case itself
/// lies in its knob's safe range, else kExitOutsideTolerance. Collective (the FEM), the DEM on rank 0.
int validate_stability(const ValidateOptions& options);

}  // namespace demfem::validation
