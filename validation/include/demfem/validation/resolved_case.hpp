#pragma once
// One mechanism for every override: the case file is parsed, its `[quick]` table (with --quick)
// and then each `--set key=value` are applied to the TOML document itself, relative paths are
// made absolute, and the result is written next to the outputs. Every module then reads its own
// table from that resolved file, checks its own keys, and the run records exactly what it used.
#include <string>
#include <vector>

namespace demfem::validation {

/// Writes the resolved case to out_path. `key` is a dotted path such as `dem.bond_modulus` or
/// `spheres.eps`; `value` is TOML (`0.9`, `true`, `"clamped"`, `[0, 0.01]`) or a bare word taken as
/// a string. InputError for a malformed assignment, a value that would replace a table (an inline table
/// replaces one), or a
/// `[quick]` entry that is not a dotted key.
void write_resolved_case(const std::string& case_path, bool quick, const std::vector<std::string>& assignments,
                         const std::string& out_path);

/// A reader's message about the resolved file in the user's terms: every mention of resolved_path becomes the
/// case file the user wrote, with what changed it (`with [quick]`, `with its --set values`).
std::string in_users_terms(std::string message, const std::string& resolved_path, const std::string& case_path, bool quick,
                           bool overrides);

}  // namespace demfem::validation
