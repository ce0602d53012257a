#pragma once
// `demfem properties IMAGE ... --out props.json`: the pore-space descriptors of a binary image (issue 16).
namespace CLI {
class App;
}

namespace demfem::properties {

void add_commands(CLI::App& app, int& exit_code);

}  // namespace demfem::properties
