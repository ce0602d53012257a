#pragma once
// `demfem properties IMAGE ... --out props.json`: the pore-space descriptors of a binary image (issue 16).
namespace CLI {
class App;
}

namespace demfem::properties {

struct VoxelizeOptions;

void add_commands(CLI::App& app, int& exit_code);
/// --voxel-rule and --sphere-growth, for every command that turns DEM states into images.
void add_voxelize_options(CLI::App* command, VoxelizeOptions& options);

}  // namespace demfem::properties
