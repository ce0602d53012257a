// demfem-fem: the `mesh` and `fem` commands of demfem, the ones that need CGAL, deal.II, PETSc and MPI. The
// `demfem` front hands their command lines here (see demfem.cpp); run directly it takes the same words.
#include <CLI/CLI.hpp>

#include "demfem/common/cli_exit.hpp"
#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/fem/cli.hpp"
#include "demfem/meshing/tets_cli.hpp"

int main(int argc, char** argv) {
  return demfem::run_guarded("demfem", [&]() -> int {
    CLI::App app{"demfem " + demfem::demfem_version() + ": the tetrahedral mesh and the FEM"};
    app.require_subcommand(1);
    int exit_code = demfem::kExitOk;
    demfem::meshing::add_tets_commands(app, exit_code);
    demfem::fem::add_commands(app, exit_code);
    try {
      app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      return demfem::exit_on_parse_error(app, e, "demfem");
    }
    return exit_code;
  });
}
