#include "demfem/fem/case_table.hpp"

#include <fmt/format.h>

#include "demfem/common/case_table.hpp"
#include "demfem/common/error.hpp"

namespace demfem::fem {

void read_fem_table(const CaseDocument& document, Problem& problem, bool& vtu) {
  const toml::table* table = document.table("fem");
  if (!table) return;
  try {
    TableReader r(*table, "fem");
    problem.degree = int(r.integer("degree", problem.degree, 1, 2));
    if (r.has("boundary")) problem.loading = loading_from_name(r.string("boundary", ""));
    if (r.has("youngs_modulus")) throw InputError("fem.youngs_modulus is now fem.young_modulus, as the DEM's keys are");
    problem.material.young_modulus = r.number("young_modulus", problem.material.young_modulus);
    problem.material.poisson_ratio = r.number("poisson_ratio", problem.material.poisson_ratio);
    problem.solver.preconditioner = r.string("preconditioner", problem.solver.preconditioner);
    problem.solver.relative_tolerance = r.number("relative_tolerance", problem.solver.relative_tolerance);
    problem.solver.max_iterations = int(r.integer("max_iterations", problem.solver.max_iterations, 1, 100000000));
    problem.solver.gamg_agg_nsmooths = int(r.integer("gamg_agg_nsmooths", problem.solver.gamg_agg_nsmooths, -1, 100));
    vtu = r.boolean("vtu", vtu);
    if (r.has("strains")) problem.strains = r.numbers("strains");
    r.reject_unknown();
  } catch (const InputError& e) {
    throw InputError(fmt::format("case {}: {}", document.path(), e.what()));
  }
}

}  // namespace demfem::fem
