#pragma once
namespace CLI {
class App;
}
namespace demfem::meshing {
/// Registers `generate`, `convert`, `spheres`, `sweep-spheres` on app; a command sets exit_code.
void add_commands(CLI::App& app, int& exit_code);
}  // namespace demfem::meshing
