#include "demfem/fem/mpi.hpp"

#include <deal.II/base/mpi.h>

#include <optional>
#include <stdexcept>
#include <string>

#include "demfem/common/error.hpp"

namespace demfem::fem {

struct MpiSession::Impl {
  std::optional<dealii::Utilities::MPI::MPI_InitFinalize> init;
};

MpiSession::MpiSession(int& argc, char**& argv) : impl_(std::make_unique<Impl>()) {
  int initialized = 0;
  MPI_Initialized(&initialized);
  // One thread per rank: the measured solver settings are per core (fem-meshing.md §0).
  if (!initialized) impl_->init.emplace(argc, argv, 1);
}

MpiSession::~MpiSession() = default;

int MpiSession::rank() { return static_cast<int>(dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD)); }
int MpiSession::size() { return static_cast<int>(dealii::Utilities::MPI::n_mpi_processes(MPI_COMM_WORLD)); }

void broadcast_mesh(meshing::TetMesh& mesh) {
  // Flat buffers: counts first, then coordinates, tets (as 64-bit) and boundary triangles.
  unsigned long long counts[3] = {mesh.vertices.size(), mesh.tets.size(), mesh.boundary.size()};
  MPI_Bcast(counts, 3, MPI_UNSIGNED_LONG_LONG, 0, MPI_COMM_WORLD);
  mesh.vertices.resize(counts[0]);
  mesh.tets.resize(counts[1]);
  mesh.boundary.resize(counts[2]);
  MPI_Bcast(mesh.vertices.data(), static_cast<int>(3 * counts[0]), MPI_DOUBLE, 0, MPI_COMM_WORLD);
  static_assert(sizeof(std::size_t) == sizeof(unsigned long long), "size_t must be 64-bit");
  MPI_Bcast(mesh.tets.data(), static_cast<int>(4 * counts[1]), MPI_UNSIGNED_LONG_LONG, 0, MPI_COMM_WORLD);
  std::vector<unsigned long long> tri(4 * counts[2]);
  for (std::size_t t = 0; t < mesh.boundary.size(); ++t) {
    for (int c = 0; c < 3; ++c) tri[4 * t + static_cast<std::size_t>(c)] = mesh.boundary[t].vertices[static_cast<std::size_t>(c)];
    tri[4 * t + 3] = static_cast<unsigned long long>(mesh.boundary[t].id);
  }
  MPI_Bcast(tri.data(), static_cast<int>(tri.size()), MPI_UNSIGNED_LONG_LONG, 0, MPI_COMM_WORLD);
  for (std::size_t t = 0; t < mesh.boundary.size(); ++t) {
    for (int c = 0; c < 3; ++c) mesh.boundary[t].vertices[static_cast<std::size_t>(c)] = tri[4 * t + static_cast<std::size_t>(c)];
    mesh.boundary[t].id = static_cast<int>(tri[4 * t + 3]);
  }
  double box[6] = {mesh.box.lo[0], mesh.box.lo[1], mesh.box.lo[2], mesh.box.hi[0], mesh.box.hi[1], mesh.box.hi[2]};
  MPI_Bcast(box, 6, MPI_DOUBLE, 0, MPI_COMM_WORLD);
  mesh.box.lo = {box[0], box[1], box[2]};
  mesh.box.hi = {box[3], box[4], box[5]};
}

void broadcast_points(std::vector<std::array<double, 3>>& points) {
  unsigned long long count = points.size();
  MPI_Bcast(&count, 1, MPI_UNSIGNED_LONG_LONG, 0, MPI_COMM_WORLD);
  points.resize(count);
  MPI_Bcast(points.data(), static_cast<int>(3 * count), MPI_DOUBLE, 0, MPI_COMM_WORLD);
}

bool broadcast_flag(bool flag) {
  int value = flag ? 1 : 0;
  MPI_Bcast(&value, 1, MPI_INT, 0, MPI_COMM_WORLD);
  return value != 0;
}

void broadcast_numbers(std::vector<double>& numbers) {
  MPI_Bcast(numbers.data(), static_cast<int>(numbers.size()), MPI_DOUBLE, 0, MPI_COMM_WORLD);
}

void on_root_then_share(const std::function<void()>& work) {
  int kind = 0;  // 0 ok, 2 input error, 3 run error, 4 other
  std::string message;
  if (MpiSession::rank() == 0) {
    try {
      work();
    } catch (const InputError& e) {
      kind = 2, message = e.what();
    } catch (const RunError& e) {
      kind = 3, message = e.what();
    } catch (const std::exception& e) {
      kind = 4, message = e.what();
    }
  }
  MPI_Bcast(&kind, 1, MPI_INT, 0, MPI_COMM_WORLD);
  if (kind == 0) return;
  int length = static_cast<int>(message.size());
  MPI_Bcast(&length, 1, MPI_INT, 0, MPI_COMM_WORLD);
  message.resize(static_cast<std::size_t>(length));
  MPI_Bcast(message.data(), length, MPI_CHAR, 0, MPI_COMM_WORLD);
  if (kind == 2) throw InputError(message);
  if (kind == 3) throw RunError(message);
  throw std::runtime_error(message);
}

}  // namespace demfem::fem
