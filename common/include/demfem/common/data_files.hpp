#pragma once
// Where the programs find the files shipped beside them (issue 15 item 5): the plot scripts and the case
// files live in share/demfem/ next to the programs' bin/ folder, as `cmake --install` lays them out; the
// build tree mirrors that layout (build/share/demfem links to the sources), so no source path is compiled in.
#include <string>
#include <vector>

namespace demfem {

/// share/demfem/NAME beside the running program's folder (NAME: "scripts" or "cases").
std::string data_directory(const std::string& name);

/// Draws a figure with share/demfem/scripts/SCRIPT and the configured python (DEMFEM_PYTHON, by default
/// Debian's /usr/bin/python3, which has matplotlib), passing
/// `arguments`. The results are written before the figures are drawn from them, so a figure that cannot be
/// drawn is a warning on stderr, not a failure of the run. Returns whether it was drawn.
bool draw_plot(const std::string& script, const std::vector<std::string>& arguments);

}  // namespace demfem
