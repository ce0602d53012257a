// demfem: one subcommand per building block (DESIGN.md §1). Each module registers its own
// subcommands; this file only wires them together and maps errors to exit codes.
//
// The front loads only the image, sphere-model and DEM code (issue 15 item 4): `mesh` and `fem` live in
// `demfem-fem` beside it (CGAL, deal.II, PETSc, MPI: about 200 shared libraries and 0.3 s to load), to which
// their command lines are handed whole, --help included, by exec. So `demfem spheres` or `demfem dem`
// never maps deal.II, and `mpirun -np N demfem fem ...` runs N ranks of demfem-fem.
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "demfem/common/cli_exit.hpp"
#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/dem/cli.hpp"
#include "demfem/meshing/cli.hpp"
#include "demfem/properties/cli.hpp"
#include "demfem/study/cli.hpp"
#ifdef DEMFEM_WITH_FEM
#include "demfem/fem/cli.hpp"
#include "demfem/meshing/tets_cli.hpp"
#endif

namespace {

#ifdef DEMFEM_WITH_FEM
/// The program beside this one's executable (found through /proc/self/exe, so a symlink or PATH entry to
/// `demfem` still finds the build's or the prefix's own demfem-fem).
std::string sibling_program(const std::string& name) {
  std::vector<char> path(4096);
  const ssize_t n = readlink("/proc/self/exe", path.data(), path.size() - 1);
  if (n <= 0) throw demfem::RunError(fmt::format("cannot find the demfem executable's directory: {}", std::strerror(errno)));
  std::string self(path.data(), std::size_t(n));
  return self.substr(0, self.rfind('/') + 1) + name;
}

/// Registers `command` as handed on to `program`: everything after the command name is its, unparsed.
void add_forwarded_command(CLI::App& app, const char* command, const char* summary, const char* program, char* argv0) {
  CLI::App* sub = app.add_subcommand(command, summary);
  sub->prefix_command();
  sub->set_help_flag();  // `demfem fem --help` is the full program's help
  sub->callback([sub, command, program, argv0] {
    const std::string path = sibling_program(program);
    std::vector<std::string> words{argv0, command};
    for (const std::string& word : sub->remaining()) words.push_back(word);
    std::vector<char*> args;
    for (std::string& word : words) args.push_back(word.data());
    args.push_back(nullptr);
    execv(path.c_str(), args.data());
    throw demfem::RunError(fmt::format("cannot start {} for `demfem {}`: {}", path, command, std::strerror(errno)));
  });
}
#endif

}  // namespace

int main(int argc, char** argv) {
  return demfem::run_guarded("demfem", [&]() -> int {
    CLI::App app{"demfem " + demfem::demfem_version() +
                 ": micro-CT image -> bonded-sphere DEM model and tetrahedral FEM model"};
    app.require_subcommand(1);
    int exit_code = demfem::kExitOk;
    demfem::meshing::add_commands(app, exit_code);
    demfem::dem::add_commands(app, exit_code);
    demfem::properties::add_commands(app, exit_code);
    demfem::study::add_commands(app, exit_code);
#ifdef DEMFEM_WITH_FEM
    add_forwarded_command(app, "mesh", demfem::meshing::kMeshCommandSummary, "demfem-fem", argv[0]);
    add_forwarded_command(app, "fem", demfem::fem::kFemCommandSummary, "demfem-fem", argv[0]);
#endif
    try {
      app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      return demfem::exit_on_parse_error(app, e, "demfem");
    }
    return exit_code;
  });
}
