#include "demfem/common/data_files.hpp"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <iostream>

#include <fmt/format.h>

namespace demfem {
namespace {

/// The shell word for `text`: single-quoted, with each ' written as '\''.
std::string shell_quoted(const std::string& text) {
  std::string out = "'";
  for (char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

}  // namespace

std::string data_directory(const std::string& name) {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return "share/demfem/" + name;  // no /proc (not Linux): relative to the working folder
  return (self.parent_path().parent_path() / "share" / "demfem" / name).lexically_normal().string();
}

bool draw_plot(const std::string& script, const std::vector<std::string>& arguments) {
  const std::string path = data_directory("scripts") + "/" + script;
  std::string command = shell_quoted(DEMFEM_PYTHON) + " " + shell_quoted(path);
  for (const std::string& a : arguments) command += " " + shell_quoted(a);
  if (!std::filesystem::exists(path)) {
    std::cerr << fmt::format("warning: the figures were not drawn: {} is missing (the results are written)\n", path);
    return false;
  }
  if (std::system(command.c_str()) != 0) {
    std::cerr << fmt::format("warning: the figures were not drawn: `{}` failed (the results are written)\n", command);
    return false;
  }
  return true;
}

}  // namespace demfem
