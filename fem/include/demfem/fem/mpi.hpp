#pragma once
// MPI + PETSc lifetime for programs that use the FEM (deal.II's MPI_InitFinalize behind a pimpl).
#include <array>
#include <functional>
#include <memory>
#include <vector>

#include "demfem/meshing/tet_mesh.hpp"

namespace demfem::fem {

class MpiSession {
 public:
  /// Initialises MPI and PETSc once per process (later sessions are no-ops); one thread per rank.
  MpiSession(int& argc, char**& argv);
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;

  static int rank();
  static int size();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Sends rank 0's mesh to every rank (collective).
void broadcast_mesh(meshing::TetMesh& mesh);

/// Sends rank 0's points to every rank (collective).
void broadcast_points(std::vector<std::array<double, 3>>& points);

/// Rank 0's value of `flag` on every rank (collective).
bool broadcast_flag(bool flag);

/// Rank 0's values of `numbers` (of the same count on every rank) on every rank (collective): a decision only
/// rank 0 can make, from data only rank 0 holds, reaches the ranks that must take part in what it decides.
void broadcast_numbers(std::vector<double>& numbers);

/// Rank 0 does `work`; its error (if any) is re-thrown with the same kind (InputError, RunError)
/// on every rank, so no rank is left waiting in a collective call. Collective; also a barrier.
void on_root_then_share(const std::function<void()>& work);

}  // namespace demfem::fem
