#pragma once
namespace CLI {
class App;
}
namespace demfem::meshing {
/// The line `demfem --help` shows for `mesh`; the light `demfem` front shows it without loading CGAL.
inline constexpr const char* kMeshCommandSummary = "clean the solid and mesh it with CGAL Mesh_3 (tetrahedra, flat box faces)";
/// Registers `mesh` (voxel image -> CGAL tetrahedral mesh -> .msh/.vtu/stats) on app; the
/// command sets exit_code.
void add_tets_commands(CLI::App& app, int& exit_code);
}  // namespace demfem::meshing
