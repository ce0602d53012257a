#pragma once
namespace CLI {
class App;
}
namespace demfem::meshing {
/// Registers `mesh` (voxel image -> CGAL tetrahedral mesh -> .msh/.vtu/stats) on app; the
/// command sets exit_code.
void add_tets_commands(CLI::App& app, int& exit_code);
}  // namespace demfem::meshing
