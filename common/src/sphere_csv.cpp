#include "demfem/common/sphere_csv.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iterator>

#include <fmt/format.h>

#include "demfem/common/error.hpp"

namespace demfem {
namespace {

std::string trim(const std::string& s) {
  const auto first = s.find_first_not_of(" \t\r");
  if (first == std::string::npos) return "";
  const auto last = s.find_last_not_of(" \t\r");
  return s.substr(first, last - first + 1);
}

}  // namespace

std::vector<Sphere> read_spheres_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(fmt::format("cannot open sphere file {}", path));
  std::string line;
  if (!std::getline(in, line)) throw InputError(fmt::format("{} is empty (expected header x,y,z,r)", path));
  std::string header;
  for (char c : line)
    if (c != ' ' && c != '\t' && c != '\r') header += c;
  if (header != "x,y,z,r") throw InputError(fmt::format("{}: header is '{}', expected x,y,z,r", path, trim(line)));
  std::vector<Sphere> spheres;
  std::size_t line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (trim(line).empty()) continue;
    double v[4];
    const char* p = line.c_str();
    for (int k = 0; k < 4; ++k) {
      char* end = nullptr;
      v[k] = std::strtod(p, &end);
      if (end == p) throw InputError(fmt::format("{}:{}: malformed line '{}'", path, line_no, trim(line)));
      p = end;
      while (*p == ' ' || *p == '\t') ++p;
      if (k < 3) {
        if (*p != ',') throw InputError(fmt::format("{}:{}: expected 4 comma-separated values", path, line_no));
        ++p;
      }
    }
    while (*p == ' ' || *p == '\t' || *p == '\r') ++p;
    if (*p != '\0') throw InputError(fmt::format("{}:{}: trailing text after 4 values", path, line_no));
    for (double x : v)
      if (!std::isfinite(x)) throw InputError(fmt::format("{}:{}: value is not a finite number", path, line_no));
    if (!(v[3] > 0)) throw InputError(fmt::format("{}:{}: radius {} is not positive", path, line_no, v[3]));
    spheres.push_back({v[0], v[1], v[2], v[3]});
  }
  if (spheres.empty()) throw InputError(fmt::format("{} holds no spheres", path));
  return spheres;
}

void write_spheres_csv(const std::string& path, const std::vector<Sphere>& spheres) {
  std::ofstream out(path);
  if (!out) throw InputError(fmt::format("cannot write {}", path));
  // Formatted into one buffer and written once (a string per line was a tenth of `demfem spheres`).
  fmt::memory_buffer text;
  fmt::format_to(std::back_inserter(text), "x,y,z,r\n");
  for (const Sphere& s : spheres) fmt::format_to(std::back_inserter(text), "{},{},{},{}\n", s.x, s.y, s.z, s.r);
  out.write(text.data(), std::streamsize(text.size()));
  if (!out) throw InputError(fmt::format("cannot write {}", path));
}

}  // namespace demfem
