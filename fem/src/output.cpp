// ParaView output of the FEM fields: displacement, strain, stress, von Mises stress (issue 4).
#include <deal.II/numerics/data_out.h>
#include <deal.II/numerics/data_postprocessor.h>

#include <cmath>

#include <fmt/format.h>

#include "demfem/common/run_info.hpp"
#include "demfem/common/vtk_writer.hpp"
#include "system.hpp"

namespace demfem::fem::internal {
namespace {

using namespace dealii;

// Strain, stress (full 3x3 tensors) and von Mises stress from the displacement gradient, scaled
// by `factor` (the strain level over the reference strain: the problem is linear).
class StressPostprocessor : public DataPostprocessor<3> {
 public:
  StressPostprocessor(const Lame& lame, double factor) : lame_(lame), factor_(factor) {}

  void evaluate_vector_field(const DataPostprocessorInputs::Vector<3>& input,
                             std::vector<Vector<double>>& computed) const override {
    for (unsigned q = 0; q < input.solution_gradients.size(); ++q) {
      Tensor<2, 3> grad;
      for (unsigned c = 0; c < 3; ++c) grad[c] = input.solution_gradients[q][c];
      const SymmetricTensor<2, 3> strain = factor_ * symmetrize(grad);
      const SymmetricTensor<2, 3> stress =
          lame_.lambda * trace(strain) * unit_symmetric_tensor<3>() + 2 * lame_.mu * strain;
      const SymmetricTensor<2, 3> s = deviator(stress);
      Vector<double>& out = computed[q];
      for (unsigned i = 0; i < 3; ++i)
        for (unsigned j = 0; j < 3; ++j) {
          out[3 * i + j] = strain[i][j];
          out[9 + 3 * i + j] = stress[i][j];
        }
      out[18] = std::sqrt(1.5 * (s * s));
    }
  }

  std::vector<std::string> get_names() const override {
    std::vector<std::string> names(9, "strain");
    names.insert(names.end(), 9, "stress");
    names.push_back("von_mises");
    return names;
  }

  std::vector<DataComponentInterpretation::DataComponentInterpretation> get_data_component_interpretation() const override {
    std::vector<DataComponentInterpretation::DataComponentInterpretation> kinds(
        18, DataComponentInterpretation::component_is_part_of_tensor);
    kinds.push_back(DataComponentInterpretation::component_is_scalar);
    return kinds;
  }

  UpdateFlags get_needed_update_flags() const override { return update_gradients; }

 private:
  Lame lame_;
  double factor_;
};

}  // namespace

std::vector<std::string> write_fields(const SolvedFields& fields, const std::vector<double>& strains,
                                      const std::string& directory, MPI_Comm comm) {
  if (Utilities::MPI::this_mpi_process(comm) == 0) ensure_directory(directory);
  MPI_Barrier(comm);
  std::vector<std::string> files;
  std::vector<std::pair<double, std::string>> frames;
  const std::vector<std::string> names(3, "displacement");
  const std::vector<DataComponentInterpretation::DataComponentInterpretation> kinds(
      3, DataComponentInterpretation::component_is_part_of_vector);
  for (std::size_t s = 0; s < strains.size(); ++s) {
    const double factor = strains[s] / fields.reference_strain;
    PETScWrappers::MPI::Vector scaled(*fields.displacement);
    scaled *= factor;
    const StressPostprocessor postprocessor(fields.lame, factor);
    DataOut<3> data_out;
    data_out.attach_dof_handler(*fields.dof);
    data_out.add_data_vector(scaled, names, DataOut<3>::type_dof_data, kinds);
    data_out.add_data_vector(*fields.displacement, postprocessor);
    data_out.build_patches(*fields.mapping, 1);
    // zlib's fastest level: the frames of a validation run are written once and read once, and the default
    // (best compression) made writing them the most expensive stage of `validate fcc`.
    DataOutBase::VtkFlags flags;
    flags.compression_level = DataOutBase::VtkFlags::best_speed;
    data_out.set_flags(flags);
    const std::string name = fmt::format("fem_{:03d}.vtu", s);
    data_out.write_vtu_in_parallel(directory + "/" + name, comm);
    files.push_back(name);
    frames.emplace_back(strains[s], name);
  }
  if (Utilities::MPI::this_mpi_process(comm) == 0) vtk::write_pvd(directory + "/fem.pvd", frames);
  return files;
}

}  // namespace demfem::fem::internal
