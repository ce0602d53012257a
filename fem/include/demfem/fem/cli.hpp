#pragma once
namespace CLI {
class App;
}
namespace demfem::fem {
/// The line `demfem --help` shows for `fem`; the light `demfem` front shows it without loading deal.II.
inline constexpr const char* kFemCommandSummary = "linear-elastic FEM (deal.II + PETSc, MPI) of a mesh or an image";
/// Registers `fem` (mesh or image -> linear-elastic FEM -> fem.json, .pvd/.vtu) on app; the
/// command sets exit_code. Run it under `mpirun -np N demfem fem ...` for N ranks.
void add_commands(CLI::App& app, int& exit_code);
}  // namespace demfem::fem
