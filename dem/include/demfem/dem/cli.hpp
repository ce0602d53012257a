#pragma once
namespace CLI {
class App;
}
namespace demfem::dem {
/// Registers `dem` (and related DEM subcommands) on app; a command sets exit_code.
void add_commands(CLI::App& app, int& exit_code);
}  // namespace demfem::dem
