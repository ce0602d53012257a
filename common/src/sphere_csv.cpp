#include "demfem/common/sphere_csv.hpp"

#include <algorithm>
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

std::vector<double> read_number_rows(const std::string& path, const std::string& header, const std::string& kind,
                                     const std::string& rows, std::vector<std::size_t>* row_lines) {
  std::ifstream in(path);
  if (!in) throw InputError(fmt::format("cannot open {} file {}", kind, path));
  std::string line;
  if (!std::getline(in, line)) throw InputError(fmt::format("{} is empty (expected header {})", path, header));
  std::string found;
  for (char c : line)
    if (c != ' ' && c != '\t' && c != '\r') found += c;
  if (found != header) throw InputError(fmt::format("{}: header is '{}', expected {}", path, trim(line), header));
  const std::size_t columns = static_cast<std::size_t>(std::count(header.begin(), header.end(), ',')) + 1;
  std::vector<double> values;
  std::size_t line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (trim(line).empty()) continue;
    if (row_lines) row_lines->push_back(line_no);
    const char* p = line.c_str();
    for (std::size_t k = 0; k < columns; ++k) {
      char* end = nullptr;
      const double v = std::strtod(p, &end);
      if (end == p) throw InputError(fmt::format("{}:{}: malformed line '{}'", path, line_no, trim(line)));
      if (!std::isfinite(v)) throw InputError(fmt::format("{}:{}: value is not a finite number", path, line_no));
      values.push_back(v);
      p = end;
      while (*p == ' ' || *p == '\t') ++p;
      if (k + 1 < columns) {
        if (*p != ',') throw InputError(fmt::format("{}:{}: expected {} comma-separated values", path, line_no, columns));
        ++p;
      }
    }
    while (*p == ' ' || *p == '\t' || *p == '\r') ++p;
    if (*p != '\0') throw InputError(fmt::format("{}:{}: trailing text after {} values", path, line_no, columns));
  }
  if (values.empty()) throw InputError(fmt::format("{} holds no {}", path, rows));
  return values;
}

std::vector<Sphere> read_spheres_csv(const std::string& path) {
  std::vector<std::size_t> lines;
  const std::vector<double> v = read_number_rows(path, "x,y,z,r", "sphere", "spheres", &lines);
  std::vector<Sphere> spheres;
  for (std::size_t k = 0; k < v.size(); k += 4) {
    if (!(v[k + 3] > 0)) throw InputError(fmt::format("{}:{}: radius {} is not positive", path, lines[k / 4], v[k + 3]));
    spheres.push_back({v[k], v[k + 1], v[k + 2], v[k + 3]});
  }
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
