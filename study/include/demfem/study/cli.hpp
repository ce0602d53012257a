#pragma once
// `demfem study STUDY.toml --out DIR` and `demfem study list` (issue 17).
namespace CLI {
class App;
}

namespace demfem::study {

void add_commands(CLI::App& app, int& exit_code);

}  // namespace demfem::study
