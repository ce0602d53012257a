#pragma once
namespace CLI {
class App;
}
namespace demfem::fem {
/// Registers `fem` (mesh or image -> linear-elastic FEM -> fem.json, .pvd/.vtu) on app; the
/// command sets exit_code. Run it under `mpirun -np N demfem fem ...` for N ranks.
void add_commands(CLI::App& app, int& exit_code);
}  // namespace demfem::fem
