#include "demfem/fem/case_table.hpp"

#include <string>
#include <vector>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "demfem/common/case_tables.hpp"
#include "demfem/common/error.hpp"

namespace demfem::fem {

void load_fem_table(const std::string& path, Problem& problem, bool& vtu) {
  toml::table table;
  try {
    table = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    throw InputError(fmt::format("case {}: {}", path, e.description()));
  }
  std::vector<std::string> entries;
  for (const auto& [name, entry] : table) entries.emplace_back(name.str());
  check_case_entries(entries, path);
  const toml::node* node = table.get("fem");
  if (node == nullptr) return;
  const toml::table* fem = node->as_table();
  if (fem == nullptr) throw InputError(fmt::format("case {}: [fem] must be a table", path));
  for (const auto& [key_view, value] : *fem) {
    const std::string key(key_view.str());
    const std::string where = fmt::format("case {}: fem.{}", path, key);
    const auto number = [&] {
      if (const auto v = value.value<double>()) return *v;
      throw InputError(where + " must be a number");
    };
    const auto text = [&] {
      if (const auto v = value.value<std::string>()) return *v;
      throw InputError(where + " must be a string");
    };
    if (key == "degree") problem.degree = static_cast<int>(number());
    else if (key == "boundary") problem.loading = loading_from_name(text());
    else if (key == "youngs_modulus") problem.material.youngs_modulus = number();
    else if (key == "poisson_ratio") problem.material.poisson_ratio = number();
    else if (key == "preconditioner") problem.solver.preconditioner = text();
    else if (key == "relative_tolerance") problem.solver.relative_tolerance = number();
    else if (key == "max_iterations") problem.solver.max_iterations = static_cast<int>(number());
    else if (key == "gamg_agg_nsmooths") problem.solver.gamg_agg_nsmooths = static_cast<int>(number());
    else if (key == "vtu") {
      const auto v = value.value_exact<bool>();
      if (!v) throw InputError(where + " must be true or false");
      vtu = *v;
    } else if (key == "strains") {
      const toml::array* a = value.as_array();
      if (a == nullptr) throw InputError(where + " must be an array of numbers");
      problem.strains.clear();
      for (const auto& e : *a) {
        const auto v = e.value<double>();
        if (!v) throw InputError(where + " must be an array of numbers");
        problem.strains.push_back(*v);
      }
    } else {
      throw InputError(fmt::format("case {}: unknown key fem.{}", path, key));
    }
  }
}

}  // namespace demfem::fem
