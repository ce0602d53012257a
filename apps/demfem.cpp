// demfem: one subcommand per building block (DESIGN.md §1). Each module registers its own
// subcommands; this file only wires them together and maps errors to exit codes.
#include <CLI/CLI.hpp>

#include "demfem/common/cli_exit.hpp"
#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/dem/cli.hpp"
#include "demfem/meshing/cli.hpp"
#ifdef DEMFEM_WITH_FEM
#include "demfem/fem/cli.hpp"
#include "demfem/meshing/tets_cli.hpp"
#endif

int main(int argc, char** argv) {
  return demfem::run_guarded("demfem", [&]() -> int {
    CLI::App app{"demfem " + demfem::demfem_version() +
                 ": micro-CT image -> bonded-sphere DEM model and tetrahedral FEM model"};
    app.require_subcommand(1);
    int exit_code = demfem::kExitOk;
    demfem::meshing::add_commands(app, exit_code);
    demfem::dem::add_commands(app, exit_code);
#ifdef DEMFEM_WITH_FEM
    demfem::meshing::add_tets_commands(app, exit_code);
    demfem::fem::add_commands(app, exit_code);
#endif
    try {
      app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      return demfem::exit_on_parse_error(app, e, "demfem");
    }
    return exit_code;
  });
}
