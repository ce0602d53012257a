#pragma once
// Private to demfem_fem: the deal.II objects shared by the solver, grid and output translation
// units (split so that each heavy deal.II TU compiles on its own; see fem/CMakeLists.txt).
#include <deal.II/base/index_set.h>
#include <deal.II/distributed/fully_distributed_tria.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/fe/fe_system.h>
#include <deal.II/fe/mapping_fe.h>
#include <deal.II/lac/petsc_vector.h>

#include <string>
#include <vector>

#include "demfem/fem/elasticity.hpp"

namespace demfem::fem::internal {

/// This rank's part of mesh (identical on every rank) as a fully distributed simplex
/// triangulation with the mesh's boundary ids (TetMesh::boundary): a partition of the tets plus
/// one layer of ghost cells. Cells keep the mesh's vertex order, and a cell's coarse cell id is
/// its tet number in mesh. Returns the mesh vertex of each local vertex. Collective.
std::vector<std::size_t> build_triangulation(const meshing::TetMesh& mesh, dealii::parallel::fullydistributed::Triangulation<3>& tria);

/// Lamé parameters from E and nu.
struct Lame {
  double lambda = 0, mu = 0;
};
Lame lame(const Material& material);

/// What output.cpp needs to write the fields of one solved problem.
struct SolvedFields {
  const dealii::DoFHandler<3>* dof = nullptr;
  const dealii::Mapping<3>* mapping = nullptr;
  const dealii::PETScWrappers::MPI::Vector* displacement = nullptr;  // ghosted, at the reference strain
  double reference_strain = 0;
  Lame lame;
};

/// Writes DIR/fem_NNN.vtu per strain (displacement, strain, stress, von Mises) and DIR/fem.pvd
/// (time = strain); returns the .vtu names relative to DIR. Collective.
std::vector<std::string> write_fields(const SolvedFields& fields, const std::vector<double>& strains,
                                      const std::string& directory, MPI_Comm comm);

}  // namespace demfem::fem::internal
